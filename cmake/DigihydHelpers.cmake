# One place for per-target settings: C++20, warnings (PRIVATE), optional sanitizers.

function(digihyd_target_settings target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion -Wnon-virtual-dtor)
  if(DIGIHYD_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# digihyd_add_library(<folder> SOURCES ... DEPS ...): target digihyd_<folder>, alias digihyd::<folder>.
function(digihyd_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(digihyd_${name} ${ARG_SOURCES})
  add_library(digihyd::${name} ALIAS digihyd_${name})
  target_include_directories(digihyd_${name} PUBLIC ${PROJECT_SOURCE_DIR})
  target_link_libraries(digihyd_${name} PUBLIC ${ARG_DEPS})
  digihyd_target_settings(digihyd_${name})
endfunction()

# digihyd_add_test(<name> SOURCES ... DEPS ...): one GoogleTest executable registered with ctest.
function(digihyd_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  digihyd_target_settings(${name})
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "DIGIHYD_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
endfunction()
