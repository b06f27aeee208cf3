foreach(name reference_generator delay_compensation p_controller controller_config)
  digihyd_add_test(mbdc_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::mbdc)
endforeach()
