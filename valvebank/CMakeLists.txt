# Placeholder until the folder gets its sources.
add_library(digihyd_valvebank INTERFACE)
add_library(digihyd::valvebank ALIAS digihyd_valvebank)
target_include_directories(digihyd_valvebank INTERFACE ${PROJECT_SOURCE_DIR})
