# The digihyd program: thin command wrappers over the libraries.
add_executable(digihyd
  main.cpp
  completion.cpp
  simulate_command.cpp
  linearize_command.cpp
  fit_command.cpp
  diagnose_command.cpp
  rig_log_command.cpp
  envelope_command.cpp
  sweep_command.cpp
  study_command.cpp
  size_command.cpp
  compare_command.cpp
  tune_command.cpp
  bench_command.cpp)
target_include_directories(digihyd PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(digihyd PRIVATE digihyd::sim digihyd::plant digihyd::calibration digihyd::study digihyd::size
                                      CLI11::CLI11 fmt::fmt
                                      nlohmann_json::nlohmann_json)
digihyd_target_settings(digihyd)

# Shipped configurations are found relative to the program (core/data_dir.h): mirror the
# install layout here so build/cli/digihyd finds them too.
digihyd_link_build_tree_data(${CMAKE_CURRENT_BINARY_DIR})

# Bash completion, generated from the program's own command-line definition.
add_custom_command(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/digihyd.bash
                   COMMAND digihyd completion bash > ${CMAKE_CURRENT_BINARY_DIR}/digihyd.bash
                   DEPENDS digihyd
                   COMMENT "bash completion for digihyd")
add_custom_target(digihyd_bash_completion ALL DEPENDS ${CMAKE_CURRENT_BINARY_DIR}/digihyd.bash)

install(TARGETS digihyd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/digihyd.bash
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME digihyd)
