digihyd_add_test(cli_test SOURCES cli_test.cpp DEPS nlohmann_json::nlohmann_json)
add_dependencies(cli_test digihyd)
target_compile_definitions(cli_test PRIVATE DIGIHYD_EXE="$<TARGET_FILE:digihyd>"
                                            DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
digihyd_add_test(cli_envelope_command_test SOURCES envelope_command_test.cpp
                 DEPS nlohmann_json::nlohmann_json)
add_dependencies(cli_envelope_command_test digihyd)
target_compile_definitions(cli_envelope_command_test PRIVATE DIGIHYD_EXE="$<TARGET_FILE:digihyd>"
                                                             DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
if(DIGIHYD_WITH_MPI)
  target_compile_definitions(cli_envelope_command_test PRIVATE DIGIHYD_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
digihyd_add_test(cli_tune_command_test SOURCES tune_command_test.cpp
                 DEPS nlohmann_json::nlohmann_json)
add_dependencies(cli_tune_command_test digihyd)
target_compile_definitions(cli_tune_command_test PRIVATE DIGIHYD_EXE="$<TARGET_FILE:digihyd>"
                                                         DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
target_include_directories(cli_tune_command_test PRIVATE ${PROJECT_SOURCE_DIR})
# tests/cli/digihyd_process.h, the fixture these share.
target_include_directories(cli_test PRIVATE ${PROJECT_SOURCE_DIR})
target_include_directories(cli_envelope_command_test PRIVATE ${PROJECT_SOURCE_DIR})

digihyd_add_test(cli_completion_test SOURCES completion_test.cpp ${PROJECT_SOURCE_DIR}/cli/completion.cpp
                 DEPS CLI11::CLI11 fmt::fmt)
target_include_directories(cli_completion_test PRIVATE ${PROJECT_SOURCE_DIR})

digihyd_add_test(cli_sweep_command_test SOURCES sweep_command_test.cpp)
add_dependencies(cli_sweep_command_test digihyd)
target_compile_definitions(cli_sweep_command_test PRIVATE DIGIHYD_EXE="$<TARGET_FILE:digihyd>"
                                                          DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
target_include_directories(cli_sweep_command_test PRIVATE ${PROJECT_SOURCE_DIR})
digihyd_add_test(cli_size_command_test SOURCES size_command_test.cpp
                 DEPS nlohmann_json::nlohmann_json)
add_dependencies(cli_size_command_test digihyd)
target_compile_definitions(cli_size_command_test PRIVATE DIGIHYD_EXE="$<TARGET_FILE:digihyd>"
                                                         DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
target_include_directories(cli_size_command_test PRIVATE ${PROJECT_SOURCE_DIR})
if(DIGIHYD_WITH_MPI)
  target_compile_definitions(cli_size_command_test PRIVATE DIGIHYD_MPIEXEC="${MPIEXEC_EXECUTABLE}")
endif()
digihyd_add_test(cli_diagnose_command_test SOURCES diagnose_command_test.cpp
                 DEPS nlohmann_json::nlohmann_json)
add_dependencies(cli_diagnose_command_test digihyd)
target_compile_definitions(cli_diagnose_command_test PRIVATE DIGIHYD_EXE="$<TARGET_FILE:digihyd>"
                                                             DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
target_include_directories(cli_diagnose_command_test PRIVATE ${PROJECT_SOURCE_DIR})
digihyd_add_test(cli_compare_command_test SOURCES compare_command_test.cpp
                 DEPS nlohmann_json::nlohmann_json)
add_dependencies(cli_compare_command_test digihyd)
target_compile_definitions(cli_compare_command_test PRIVATE DIGIHYD_EXE="$<TARGET_FILE:digihyd>"
                                                            DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}")
target_include_directories(cli_compare_command_test PRIVATE ${PROJECT_SOURCE_DIR})
# Several rig logs: written by the independent rig simulator (tests/calibration/independent_rig).
digihyd_add_test(cli_fit_command_test SOURCES fit_command_test.cpp
                 DEPS nlohmann_json::nlohmann_json)
add_dependencies(cli_fit_command_test digihyd independent_rig_log)
target_compile_definitions(cli_fit_command_test PRIVATE DIGIHYD_EXE="$<TARGET_FILE:digihyd>"
                                                        DIGIHYD_SOURCE="${PROJECT_SOURCE_DIR}"
                                                        INDEPENDENT_RIG_LOG="$<TARGET_FILE:independent_rig_log>")
target_include_directories(cli_fit_command_test PRIVATE ${PROJECT_SOURCE_DIR})
