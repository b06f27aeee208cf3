digihyd_add_test(sim_cycle_metrics_test SOURCES cycle_metrics_test.cpp DEPS digihyd::sim)
