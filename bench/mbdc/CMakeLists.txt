add_executable(bench_mbdc mbdc_bench.cpp)
target_link_libraries(bench_mbdc PRIVATE digihyd::mbdc benchmark::benchmark
                                         benchmark::benchmark_main)
digihyd_target_settings(bench_mbdc)
