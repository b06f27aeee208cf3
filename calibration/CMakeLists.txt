# Placeholder until the folder gets its sources.
add_library(digihyd_calibration INTERFACE)
add_library(digihyd::calibration ALIAS digihyd_calibration)
target_include_directories(digihyd_calibration INTERFACE ${PROJECT_SOURCE_DIR})
