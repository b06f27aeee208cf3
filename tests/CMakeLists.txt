# tests/ mirrors the source folders: one GoogleTest file per source file.
foreach(folder core plant valvebank mbdc sim calibration study size cli)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/CMakeLists.txt)
    add_subdirectory(${folder})
  endif()
endforeach()
if(DIGIHYD_BUILD_PYTHON)
  add_subdirectory(python)
endif()

# The installed package, used from a project of its own (tests/install/). Not in a sanitizer
# build: the installed libraries would carry ASan references the consumer does not link.
if(NOT DIGIHYD_SANITIZE)
  add_test(NAME install_package
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                   -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -DCONSUMER_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install-test
                   -DGENERATOR=${CMAKE_GENERATOR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install/install_test.cmake)
  set_tests_properties(install_package PROPERTIES TIMEOUT 900)
endif()
