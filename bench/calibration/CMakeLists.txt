add_executable(calibration_bench valve_fit_bench.cpp)
target_link_libraries(calibration_bench PRIVATE digihyd::calibration benchmark::benchmark
                                                benchmark::benchmark_main)
digihyd_target_settings(calibration_bench)
