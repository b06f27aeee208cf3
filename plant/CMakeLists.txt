# Nonlinear EHVA plant, integrator and configuration loader; linear analysis (helper "linear").
digihyd_add_library(plant
  SOURCES
    actuator_plant.cpp
    integrator.cpp
    plant_integrator.cpp
    rosenbrock_integrator.cpp
    linear_analysis.cpp
    plant_config.cpp
    plant_params.cpp
  DEPS digihyd::core Eigen3::Eigen Ceres::ceres)
