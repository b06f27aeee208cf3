# Rig logs, rig-log synthesis and the Ceres valve-bank fit (issue 4).
digihyd_add_library(calibration
  SOURCES
    rig_log.cpp
    signal_conditioning.cpp
    log_conditioning.cpp
    fit_residual_model.cpp
    fit_solve.cpp
    valve_fit.cpp
    fit_choices.cpp
    fit_uncertainty.cpp
    valve_diagnosis.cpp
    rig_log_synthesis.cpp
    fit_report.cpp
  DEPS digihyd::core digihyd::plant digihyd::valvebank Ceres::ceres Eigen3::Eigen
       nlohmann_json::nlohmann_json)
