# libFuzzer targets for the parsers of user files (clang only, -DDIGIHYD_BUILD_FUZZ=ON; the
# top-level CMakeLists.txt instruments every target with ASan + UBSan and fuzzer coverage).
# scripts/fuzz builds and runs them; corpus/<name>/ holds the seeds, regressions/<name>/ every
# input that once crashed. In a test build (any compiler) the same entry points are linked with
# replay_main.cpp instead of libFuzzer, and the ctest fuzz_replay_<name> replays the
# regressions and seeds through them (also under the sanitizers of build-asan).

set(DIGIHYD_FUZZERS "")
function(digihyd_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS;SEEDS" ${ARGN})
  if(DIGIHYD_BUILD_FUZZ)
    add_executable(fuzz_${name} ${ARG_SOURCES})
    target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
    target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
    digihyd_target_settings(fuzz_${name})
    set(DIGIHYD_FUZZERS ${DIGIHYD_FUZZERS} fuzz_${name} PARENT_SCOPE)
  else()
    add_executable(fuzz_replay_${name} ${ARG_SOURCES} replay_main.cpp)
    target_link_libraries(fuzz_replay_${name} PRIVATE ${ARG_DEPS})
    digihyd_target_settings(fuzz_replay_${name})
    add_test(NAME fuzz_replay_${name}
             COMMAND fuzz_replay_${name} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${name}
                     ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name} ${ARG_SEEDS})
  endif()
endfunction()

digihyd_add_fuzzer(config SOURCES fuzz_config.cpp
                   DEPS digihyd::sim digihyd::plant digihyd::valvebank digihyd::mbdc
                   SEEDS ${PROJECT_SOURCE_DIR}/configs)
digihyd_add_fuzzer(rig_log SOURCES fuzz_rig_log.cpp DEPS digihyd::calibration)
digihyd_add_fuzzer(csv SOURCES fuzz_csv.cpp DEPS digihyd::core)

if(DIGIHYD_BUILD_FUZZ)
  add_custom_target(fuzzers DEPENDS ${DIGIHYD_FUZZERS})
endif()
