# pytest suite of the Python module (python/), run by ctest against the build tree.
add_test(NAME python_module
         COMMAND ${DIGIHYD_PYTHON} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR})
set_tests_properties(python_module PROPERTIES
  TIMEOUT 600
  ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python;DIGIHYD_EXE=$<TARGET_FILE:digihyd>;DIGIHYD_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
