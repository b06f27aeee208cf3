add_executable(bench_plant plant_bench.cpp)
target_link_libraries(bench_plant PRIVATE digihyd::plant benchmark::benchmark)
digihyd_target_settings(bench_plant)
