# One GoogleTest executable per source file of plant/.
foreach(name actuator_plant integrator rk4_step rosenbrock_integrator plant_config plant_params hydraulic_elements
             mechanical_elements)
  digihyd_add_test(plant_${name}_test SOURCES ${name}_test.cpp DEPS digihyd::plant)
endforeach()
# The plant derivative must run with Ceres Jets (the fitter differentiates through it).
target_link_libraries(plant_actuator_plant_test PRIVATE Ceres::ceres)
# Written by the "linear" helper.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/linear_analysis_test.cpp)
  digihyd_add_test(plant_linear_analysis_test SOURCES linear_analysis_test.cpp
                   DEPS digihyd::plant)
endif()
