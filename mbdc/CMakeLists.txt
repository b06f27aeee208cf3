# Controllers (controllers.md): reference generation and delay compensation, P, MBC (proportional
# valve), MBDC (valve banks), and the controller section loader / factory.
digihyd_add_library(mbdc
  SOURCES
    reference_generator.cpp
    delay_compensation.cpp
    p_controller.cpp
    velocity_request.cpp
    mbc_controller.cpp
    valve_prediction.cpp
    mbdc_controller.cpp
    computation_delay.cpp
    closed_phase.cpp
    controller_config.cpp
  DEPS digihyd::core digihyd::valvebank)
