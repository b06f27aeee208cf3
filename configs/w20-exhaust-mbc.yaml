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
  # Gain schedule over lift x rpm x dp_evo (mbdc/gain_schedule.h), filled by
  #   digihyd tune --config configs/w20-exhaust-mbc.yaml --grid default --budget 20 --cycles 16 --settled 8
  # on the default grid (81 points; each node tuned on its 3 supply pressures) from the former
  # hand-tuned table (Kp 300/200, Kff 0.7/0.8, start velocity 0.3 m/s at 900 rpm and 0.15 at
  # 400 rpm, tuned at 17 mm / 900 rpm / dp_evo 2 MPa; Kp above ~500 1/s limit-cycled in the
  # dwell there: spool 200 Hz + chamber lag). The row 12.5 mm / 820 rpm / dp_evo 2.8 then from
  #   digihyd tune --config configs/w20-exhaust-mbc.yaml --grid FILE --budget 80 --cycles 16 --settled 8
  # on that node's 3 points (0.82 -> 0.54 mm at 22 MPa over 20 cycles).
  schedule:
    # [lift_mm, rpm, dp_evo_mpa, kp_open, kp_close, kff_open, kff_close, start_velocity_m_s]
    - [8.5, 400, 0, 470.49, 291, 0.86, 0.88, 0.15]
    - [8.5, 400, 1.4, 600.36, 282.93, 0.7, 0.8, 0.15]
    - [8.5, 400, 2.8, 603.18, 501.23, 0.86, 0.8, 0.15]
    - [8.5, 820, 0, 470.49, 215.58, 0.7, 0.8, 0.276]
    - [8.5, 820, 1.4, 488.47, 219.66, 0.7, 0.8, 0.276]
    - [8.5, 820, 2.8, 498.89, 212.32, 0.78, 0.88, 0.276]
    - [8.5, 900, 0, 470.49, 250.46, 0.86, 0.88, 0.3]
    - [8.5, 900, 1.4, 483.91, 150.26, 0.7, 0.8, 0.3]
    - [8.5, 900, 2.8, 404.96, 215.58, 0.82, 0.86, 0.3]
    - [12.5, 400, 0, 488.47, 219.66, 0.7, 0.8, 0.15]
    - [12.5, 400, 1.4, 600.36, 243.52, 0.7, 0.8, 0.15]
    - [12.5, 400, 2.8, 558.29, 254.91, 0.86, 0.88, 0.15]
    - [12.5, 820, 0, 323.37, 165.81, 0.7, 0.8, 0.276]
    - [12.5, 820, 1.4, 390.05, 145.41, 0.7, 0.8, 0.276]
    - [12.5, 820, 2.8, 378.44, 177.75, 0.7722, 0.8141, 0.276]
    - [12.5, 900, 0, 317.36, 201.88, 0.73, 0.795, 0.3]
    - [12.5, 900, 1.4, 352.04, 174.78, 0.7, 0.8, 0.3]
    - [12.5, 900, 2.8, 335.72, 162.73, 0.7, 0.8, 0.3]
    - [17, 400, 0, 488.47, 219.66, 0.7, 0.8, 0.15]
    - [17, 400, 1.4, 567.52, 319.6, 0.7, 0.8, 0.15]
    - [17, 400, 2.8, 492.71, 174.59, 0.7, 0.8, 0.15]
    - [17, 820, 0, 266.51, 178.51, 0.7, 0.8, 0.276]
    - [17, 820, 1.4, 303.54, 168.35, 0.7, 0.8, 0.276]
    - [17, 820, 2.8, 300, 159.7, 0.78, 0.8, 0.276]
    - [17, 900, 0, 228.05, 165.03, 0.7, 0.8, 0.3]
    - [17, 900, 1.4, 303.18, 152.48, 0.7, 0.8, 0.3]
    - [17, 900, 2.8, 293.48, 170.24, 0.7, 0.8, 0.3]
  mbc:
    states: 101             # spool openings -1 .. 1 in 2 % steps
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
