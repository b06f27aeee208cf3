foreach(name rig_log signal_conditioning valve_response_model rig_log_synthesis valve_fit fit_report)
  digihyd_add_test(calibration_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::calibration)
endforeach()
