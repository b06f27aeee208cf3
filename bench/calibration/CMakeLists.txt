add_executable(bench_calibration valve_fit_bench.cpp)
target_link_libraries(bench_calibration PRIVATE digihyd::calibration benchmark::benchmark
                                                benchmark::benchmark_main)
digihyd_target_settings(bench_calibration)
