# One GoogleTest executable per source file of size/.
foreach(name bank_candidate bank_search gain_rule sizing_report sizing_study)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}_test.cpp)
    digihyd_add_test(size_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::size)
  endif()
endforeach()
