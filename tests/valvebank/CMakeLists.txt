# One GoogleTest program per valvebank source file.
foreach(name on_off_valve valve_switching coding flow_state_table valve_bank bank_config)
  digihyd_add_test(valvebank_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::valvebank)
endforeach()
# The switching law must run with Ceres Jets (the fit differentiates through it).
target_link_libraries(valvebank_valve_switching_test PRIVATE Ceres::ceres)
