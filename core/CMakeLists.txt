digihyd_add_library(core
  SOURCES config.cpp config_overrides.cpp csv.cpp crank_angle.cpp lift_profile.cpp
          cylinder_pressure.cpp run_sections.cpp gnuplot.cpp staging_dir.cpp number_format.cpp
  DEPS Eigen3::Eigen fmt::fmt)
# yaml-cpp stays an implementation detail: no public header includes it.
target_link_libraries(digihyd_core PRIVATE yaml-cpp)
