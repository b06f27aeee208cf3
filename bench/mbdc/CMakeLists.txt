add_executable(mbdc_bench mbdc_bench.cpp)
target_link_libraries(mbdc_bench PRIVATE digihyd::mbdc benchmark::benchmark
                                         benchmark::benchmark_main)
digihyd_target_settings(mbdc_bench)
