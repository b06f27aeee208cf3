# One test file per source file of mbdc/.
foreach(name reference_generator delay_compensation p_controller gain_schedule velocity_request mbc_controller
             pressure_damping
             valve_prediction mbdc_controller computation_delay closed_phase controller_config
             valve_paths mbdc_cost ilc ilc_store state_feedback_controller safety_supervisor)
  digihyd_add_test(mbdc_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::mbdc)
endforeach()
# Replaces the global operator new/delete: its own executable.
digihyd_add_test(mbdc_allocation_test SOURCES allocation_test.cpp DEPS digihyd::mbdc)
