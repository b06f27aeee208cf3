# One GoogleTest executable per source file of core/.
foreach(name config config_overrides csv data_dir version crank_angle lift_profile cylinder_pressure
             run_sections orifice gnuplot staging_dir number_format named_choice)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${name}_test.cpp)
    digihyd_add_test(core_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::core)
  endif()
endforeach()
