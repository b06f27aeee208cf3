# W20 exhaust valve, 900 rpm, dp_evo 2.0 MPa, supply 25 MPa: proportional valve with the
# P controller (direction-dependent gain, reference advance for delay compensation).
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
  kind: p
  period_ms: 0.2
  p:
    kp_open_per_m: 76.3   # kp_6db of `digihyd linearize` (6 dB gain margin)
    close_factor: 1.6      # closed loop, 900 rpm: 1.0 lags the fall (max 1.3 mm, closing 17 ms);
                           # 1.4 -> 0.54 mm / 13.4 ms, 1.6 -> 0.54 mm / 11.4 ms, seating 0.03 m/s
  advance:                 # start at the settled advances (the outer loop keeps adapting)
    open_ms: 2.65
    close_ms: 2.5
    adapt: true
    gain: 0.5
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
