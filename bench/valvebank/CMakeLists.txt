add_executable(valvebank_bench valvebank_bench.cpp)
target_link_libraries(valvebank_bench PRIVATE digihyd::valvebank benchmark::benchmark
                                              benchmark::benchmark_main)
digihyd_target_settings(valvebank_bench)
