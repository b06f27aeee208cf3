# W20 exhaust valve, 900 rpm, dp_evo 2.0 MPa, supply 25 MPa: proportional valve with state
# feedback and per-section feedforward (controllers.md §3, mbdc/state_feedback_controller.h).
# Every key is optional; the values below are the defaults of the "w20-exhaust" set
# (ehva-model.md §6) written out for reference.
engine:
  rpm: 900
profile:
  kind: polynomial
  open_start_deg: 110
  open_end_deg: 190
  close_start_deg: 290
  close_end_deg: 370
  max_lift_mm: 17
load:
  kind: generated
  dp_evo_mpa: 2.0
  port_pressure_mpa: 0.3
supply:
  supply_pressure_mpa: 25
  pump_max_flow_lpm: 40
  accumulator_volume_l: 0.35
  accumulator_precharge_ratio: 0.8
valves:
  kind: proportional
  proportional:
    rating_lpm: 100
    rating_dp_mpa: 3.5
    natural_frequency_hz: 200
    damping_ratio: 0.5
controller:
  kind: state
  period_ms: 0.2
  state:
    kp_open_per_m: 76.3      # the P case's kp_6db, and its close factor 1.6
    kp_close_per_m: 122
    kv_open_s_per_m: 0       # velocity / acceleration feedback: 0.05 s/m made it worse
    kv_close_s_per_m: 0
    ka_open_s2_per_m: 0
    ka_close_s2_per_m: 0
    sections_mm: [4, 15]
    # Tuned by hand at 900 rpm (10 cycles): kv 0.1 with ka 1e-4 below 15 mm gave 0.49 mm;
    # kv 0.15-0.2 or ka 2e-4 and more overdrive the rise (0.9-2 mm).
    ref_kv_s_per_m: [0.1, 0.1, 0.1]
    ref_ka_s2_per_m: [1.0e-4, 1.0e-4, 0]
    estimator_bandwidth_hz: 200
  advance:                 # the feedforward leaves less lag than P: shorter start advances
    open_ms: 1.0
    close_ms: 1.0
    adapt: true
    gain: 0.5
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
