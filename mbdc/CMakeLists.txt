# Controllers (controllers.md): reference generation and delay compensation, P, MBC (proportional
# valve), MBDC (valve banks), and the controller section loader / factory.
digihyd_add_library(mbdc
  SOURCES
    reference_generator.cpp
    delay_compensation.cpp
    p_controller.cpp
    state_feedback_controller.cpp
    gain_schedule.cpp
    velocity_request.cpp
    pressure_damping.cpp
    mbc_controller.cpp
    valve_prediction.cpp
    mbdc_cost.cpp
    valve_paths.cpp
    mbdc_controller.cpp
    computation_delay.cpp
    closed_phase.cpp
    ilc_store.cpp
    ilc.cpp
    controller_config.cpp
    safety_supervisor.cpp
  DEPS digihyd::core digihyd::valvebank)
# J is evaluated by vector code (exhaustive search) and scalar code (every other mode) that
# must round alike: no fused multiply-adds in one and not the other (mbdc/mbdc_cost.h).
target_compile_options(digihyd_mbdc PRIVATE -ffp-contract=off)
# The 4- and 8-wide vectors of the exhaustive search only live inside functions built for
# AVX2 / AVX-512 (always inlined there): GCC's note on how they would be passed is moot.
set_source_files_properties(mbdc_cost.cpp PROPERTIES COMPILE_OPTIONS -Wno-psabi)
