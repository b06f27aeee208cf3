add_executable(bench_valvebank valvebank_bench.cpp)
target_link_libraries(bench_valvebank PRIVATE digihyd::valvebank benchmark::benchmark
                                              benchmark::benchmark_main)
digihyd_target_settings(bench_valvebank)
