# The digihyd program: thin command wrappers over the libraries.
add_executable(digihyd
  main.cpp
  simulate_command.cpp
  linearize_command.cpp
  fit_command.cpp
  rig_log_command.cpp
  envelope_command.cpp
  bench_command.cpp)
target_include_directories(digihyd PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(digihyd PRIVATE digihyd::sim digihyd::plant digihyd::calibration digihyd::study
                                      CLI11::CLI11 fmt::fmt
                                      nlohmann_json::nlohmann_json)
target_compile_definitions(digihyd PRIVATE DIGIHYD_CONFIG_DIR="${PROJECT_SOURCE_DIR}/configs")
digihyd_target_settings(digihyd)
