digihyd_add_library(core
  SOURCES config.cpp config_overrides.cpp csv.cpp crank_angle.cpp lift_profile.cpp
          cylinder_pressure.cpp run_sections.cpp gnuplot.cpp staging_dir.cpp number_format.cpp
          data_dir.cpp version.cpp
  DEPS Eigen3::Eigen fmt::fmt)
# yaml-cpp stays an implementation detail: no public header includes it.
target_link_libraries(digihyd_core PRIVATE yaml-cpp)

# Found at run time relative to the program (core/data_dir.h), not at a path of this build.
set_source_files_properties(data_dir.cpp PROPERTIES
  COMPILE_DEFINITIONS DIGIHYD_RELATIVE_DATA_DIR="${DIGIHYD_RELATIVE_DATA_DIR}")

# Version and git revision, refreshed at every build (written only when they change).
set(build_info ${CMAKE_CURRENT_BINARY_DIR}/generated/digihyd_build_info.h)
add_custom_target(digihyd_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${build_info}
          -DVERSION=${PROJECT_VERSION} -P ${PROJECT_SOURCE_DIR}/cmake/DigihydBuildInfo.cmake
  BYPRODUCTS ${build_info}
  COMMENT "digihyd build info")
add_dependencies(digihyd_core digihyd_build_info)
target_include_directories(digihyd_core PRIVATE $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
