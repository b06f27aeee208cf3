foreach(name rig_log signal_conditioning valve_response_model rig_log_synthesis log_conditioning
             fit_residual_model fit_solve valve_fit fit_choices fit_report fit_uncertainty)
  digihyd_add_test(calibration_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::calibration)
endforeach()

# The independent rig simulator (shares no code with plant/ or calibration/), its log writer and
# the fit's tests on its logs.
add_library(independent_rig STATIC independent_rig/independent_rig.cpp)
target_include_directories(independent_rig PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/independent_rig)
digihyd_target_settings(independent_rig)
add_executable(independent_rig_log independent_rig/write_log_main.cpp)
target_link_libraries(independent_rig_log PRIVATE independent_rig)
digihyd_target_settings(independent_rig_log)
digihyd_add_test(calibration_independent_rig_test SOURCES independent_rig_test.cpp
                 DEPS digihyd::calibration independent_rig)
digihyd_add_test(calibration_valve_diagnosis_test SOURCES valve_diagnosis_test.cpp
                 DEPS digihyd::calibration independent_rig)
