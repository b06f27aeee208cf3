digihyd_add_test(calibration_rig_log_test SOURCES rig_log_test.cpp DEPS digihyd::calibration)
