# libFuzzer targets for the parsers of user files (clang only, -DDIGIHYD_BUILD_FUZZ=ON; the
# top-level CMakeLists.txt instruments every target with ASan + UBSan and fuzzer coverage).
# scripts/fuzz builds and runs them; corpus/<name>/ holds the seeds, regressions/<name>/ every
# input that once crashed.

set(DIGIHYD_FUZZERS "")
function(digihyd_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(fuzz_${name} ${ARG_SOURCES})
  target_link_libraries(fuzz_${name} PRIVATE ${ARG_DEPS})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  digihyd_target_settings(fuzz_${name})
  set(DIGIHYD_FUZZERS ${DIGIHYD_FUZZERS} fuzz_${name} PARENT_SCOPE)
endfunction()

digihyd_add_fuzzer(config SOURCES fuzz_config.cpp
                   DEPS digihyd::sim digihyd::plant digihyd::valvebank digihyd::mbdc)
digihyd_add_fuzzer(rig_log SOURCES fuzz_rig_log.cpp DEPS digihyd::calibration)
digihyd_add_fuzzer(csv SOURCES fuzz_csv.cpp DEPS digihyd::core)

add_custom_target(fuzzers DEPENDS ${DIGIHYD_FUZZERS})
