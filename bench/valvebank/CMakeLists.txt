add_executable(bench_valvebank bench_valvebank.cpp)
target_link_libraries(bench_valvebank PRIVATE digihyd::valvebank benchmark::benchmark
                                              benchmark::benchmark_main)
digihyd_target_settings(bench_valvebank)
