# One place for per-target settings: C++20, warnings (PRIVATE), optional sanitizers; and the one
# place library targets are made, so every folder's library is installed and exported alike.

include(GNUInstallDirs)

function(digihyd_target_settings target)
  target_compile_features(${target} PUBLIC cxx_std_20)
  set_target_properties(${target} PROPERTIES CXX_EXTENSIONS OFF)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion -Wnon-virtual-dtor)
  if(DIGIHYD_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# digihyd_add_library(<folder> SOURCES ... DEPS ...): target digihyd_<folder>, alias
# digihyd::<folder>. Call it from the folder's CMakeLists.txt: the library is installed and
# exported as digihyd::<folder> (cmake/DigihydInstall.cmake), the folder's headers go to
# include/digihyd/<folder>/, and digihyd::digihyd links it.
function(digihyd_add_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(digihyd_${name} ${ARG_SOURCES})
  add_library(digihyd::${name} ALIAS digihyd_${name})
  target_include_directories(
    digihyd_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                           $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/digihyd>)
  target_link_libraries(digihyd_${name} PUBLIC ${ARG_DEPS})
  set_target_properties(digihyd_${name} PROPERTIES EXPORT_NAME ${name})
  digihyd_target_settings(digihyd_${name})
  install(TARGETS digihyd_${name} EXPORT digihydTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
          RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/
          DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/digihyd/${name}
          FILES_MATCHING PATTERN "*.h")
  set_property(GLOBAL APPEND PROPERTY DIGIHYD_LIBRARIES ${name})
endfunction()

# digihyd_add_test(<name> SOURCES ... DEPS ...): one GoogleTest executable registered with ctest.
function(digihyd_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest GTest::gtest_main)
  digihyd_target_settings(${name})
  # Temporary files under the build tree (TMPDIR, which std::filesystem::temp_directory_path
  # reads): two checkouts testing on one machine never share a test's scratch folder.
  file(MAKE_DIRECTORY "${CMAKE_BINARY_DIR}/test-tmp")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60
                       PROPERTIES ENVIRONMENT "DIGIHYD_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
                                  ENVIRONMENT_MODIFICATION "TMPDIR=set:${CMAKE_BINARY_DIR}/test-tmp")
endfunction()
