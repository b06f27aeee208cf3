# One GoogleTest program per valvebank source file.
foreach(name on_off_valve coding flow_state_table valve_bank bank_config)
  digihyd_add_test(valvebank_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::valvebank)
endforeach()
