# W20 exhaust valve, 900 rpm, dp_evo 2.0 MPa, supply 25 MPa: proportional valve with the
# model-based controller MBC (controllers.md §5): velocity request from feedforward + P with
# the adaptive parameter table, inverse valve model over 2 % spool steps, start boost.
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
  kind: mbc
  period_ms: 0.2
  mbc:
    states: 101             # spool openings -1 .. 1 in 2 % steps
    # Tuned in closed loop at 900 rpm, dp_evo 2 MPa only (one row: the same gains at every lift
    # and speed). Kp above ~500 1/s limit-cycles in the dwell (spool 200 Hz + chamber lag);
    # Kff 0.7/0.8: the advanced reference (~0.9 ms, no request lead in MBC) already leads, and
    # the chamber's decompression flow adds velocity the feedforward does not know about
    # (Kff 0.8/0.8: settled max 0.66 mm, 0.9/0.8: 0.95 mm, 0.7/0.7: closing 15.6 ms).
    # Start velocity 0.3 m/s (was 0.6 before the closed phase): chamber A is pre-filled now,
    # and the boost only has to crack the valve.
    # 400 rpm: start velocity 0.15 m/s, the other gains as at 900 rpm (30 cycles at 400 rpm:
    # settled max 0.45 mm; 0.98 mm with the 900 rpm row alone).
    table:
      - [0.017, 900, 300, 200, 0.7, 0.8, 0.3]
      - [0.017, 400, 300, 200, 0.7, 0.8, 0.15]
    start_boost_lift_mm: 0.3  # boost until the valve has cracked
  closed_phase:
    # Pre-fill to 2 MPa (the default margin) below the cracking pressure. 30 cycles at 900 rpm,
    # settled max error mean / worst: dp_evo 2 MPa 0.39 / 0.47 mm, dp_evo 0 0.41 / 0.46 mm
    # (1 MPa: the pre-fill lifts the valve 20-80 um at dp_evo 0 in 3 of 21 cycles; 0.6 of
    # p_crack with the former 0.6 m/s boost: 0.52 / 0.64 and 0.71 / 0.80 mm).
    prefill_fraction: 1.0
  advance:
    open_ms: 0.5
    close_ms: 0.5
    adapt: true
    gain: 0.5
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
