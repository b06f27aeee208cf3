add_executable(bench_sim closed_loop_bench.cpp run_output_bench.cpp repeatability_bench.cpp)
target_link_libraries(bench_sim PRIVATE digihyd::sim benchmark::benchmark)
target_compile_definitions(bench_sim PRIVATE DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
digihyd_target_settings(bench_sim)
