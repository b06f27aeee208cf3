# Placeholder until the folder gets its sources.
add_library(digihyd_mbdc INTERFACE)
add_library(digihyd::mbdc ALIAS digihyd_mbdc)
target_include_directories(digihyd_mbdc INTERFACE ${PROJECT_SOURCE_DIR})
