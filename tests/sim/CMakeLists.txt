digihyd_add_test(sim_cycle_metrics_test SOURCES cycle_metrics_test.cpp DEPS digihyd::sim)
digihyd_add_test(sim_run_config_test SOURCES run_config_test.cpp DEPS digihyd::sim)
digihyd_add_test(sim_closed_loop_test SOURCES closed_loop_test.cpp DEPS digihyd::sim)
digihyd_add_test(sim_run_output_test SOURCES run_output_test.cpp DEPS digihyd::sim)
