# W20 exhaust valve, 900 rpm, dp_evo 2.0 MPa, supply 25 MPa: binary-coded 3+3 on/off valve
# banks driven by the model-based digital controller (MBDC). The default run of
# `digihyd simulate`.
#
# Sized by hand for this case: closing is driven only by the return springs and the chamber-B
# force (p_rail * A_B), chamber A then sits at about 6 to 9 MPa, so the tank edge sees a much
# smaller pressure drop than the supply edge and needs about twice its capacity.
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
supply:
  supply_pressure_mpa: 25
valves:
  kind: banks
  supply_bank:              # P->A: 2.5, 5, 10 L/min at 0.5 MPa
    coding: binary
    count: 3
    first_rating_lpm: 2.5
    rating_dp_mpa: 0.5
    delay_on_ms: 0.5
    transition_on_ms: 0.5
    delay_off_ms: 0.5
    transition_off_ms: 0.5
  tank_bank:                # A->T: 4.5, 9, 18 L/min at 0.5 MPa
    coding: binary
    count: 3
    first_rating_lpm: 4.5
    rating_dp_mpa: 0.5
    delay_on_ms: 0.5
    transition_on_ms: 0.5
    delay_off_ms: 0.5
    transition_off_ms: 0.5
controller:
  kind: mbdc
  period_ms: 0.2
  advance:
    open_ms: 1.0
    close_ms: 1.0
    adapt: true
    gain: 0.5
    lift_fraction: 0.3      # lag measured at 30 % lift (nearer the timing point than 50 %)
  # Gain schedule over lift x rpm x dp_evo (mbdc/gain_schedule.h), filled by
  #   digihyd tune --config configs/w20-exhaust-3p3.yaml --grid default --budget 20 --cycles 16 --settled 8
  # and a second pass from its result with --budget 12, on the default grid (81 points; each
  # node tuned on its 3 supply pressures), starting from the former
  # hand-tuned table (Kp 650/300, Kff 0.9/0.85, start velocity 0.6 m/s at 900 rpm, 0.15 at 400
  # rpm, tuned at 17 mm / 900 rpm / dp_evo 2 MPa only). Supply pressure is not a key: the
  # controller's flow model uses the measured p_S.
  schedule:
    # [lift_mm, rpm, dp_evo_mpa, kp_open, kp_close, kff_open, kff_close, start_velocity_m_s]
    - [8.5, 400, 0, 621.69, 307.11, 0.9, 0.85, 0.15]
    - [8.5, 400, 1.4, 516.61, 270.6, 0.9, 0.85, 0.15]
    - [8.5, 400, 2.8, 650, 300, 0.9, 0.85, 0.15]
    - [8.5, 820, 0, 814.01, 258.21, 0.9, 0.85, 0.528]
    - [8.5, 820, 1.4, 181.63, 375.69, 0.82, 0.93, 0.528]
    - [8.5, 820, 2.8, 384.51, 404.96, 0.9, 0.85, 0.528]
    - [8.5, 900, 0, 353.4, 382.81, 0.9, 0.85, 0.6]
    - [8.5, 900, 1.4, 650, 300, 0.9, 0.85, 0.6]
    - [8.5, 900, 2.8, 370.36, 348.56, 0.9, 0.85, 0.6]
    - [12.5, 400, 0, 481.53, 404.96, 0.9, 0.85, 0.15]
    - [12.5, 400, 1.4, 603.03, 470.49, 0.9, 0.85, 0.15]
    - [12.5, 400, 2.8, 384.51, 214.06, 0.74, 0.97, 0.15]
    - [12.5, 820, 0, 446.74, 300, 0.9, 0.85, 0.528]
    - [12.5, 820, 1.4, 203.26, 368.72, 0.9, 0.85, 0.528]
    - [12.5, 820, 2.8, 330.95, 348.55, 0.9, 0.85, 0.528]
    - [12.5, 900, 0, 321.78, 408.77, 0.98, 0.85, 0.6]
    - [12.5, 900, 1.4, 215.15, 393.73, 0.9, 0.85, 0.6]
    - [12.5, 900, 2.8, 154.15, 318.85, 0.9, 0.85, 0.6]
    - [17, 400, 0, 784.05, 288.96, 0.9, 0.93, 0.15]
    - [17, 400, 1.4, 877.41, 404.96, 0.9, 0.85, 0.15]
    - [17, 400, 2.8, 650, 404.96, 0.9, 0.85, 0.15]
    - [17, 820, 0, 284.85, 278.32, 0.9, 0.85, 0.528]
    - [17, 820, 1.4, 170.15, 329.49, 0.9, 0.85, 0.528]
    - [17, 820, 2.8, 196.01, 141.71, 0.9, 0.85, 0.528]
    - [17, 900, 0, 580.84, 244.09, 0.9, 0.85, 0.6]
    - [17, 900, 1.4, 380.92, 193.09, 0.9, 0.85, 0.6]
    - [17, 900, 2.8, 559.46, 191.29, 0.9, 0.85, 0.6]
  mbc:
    start_boost_lift_mm: 0.3  # fill chamber A (0.6 m/s request) until the valve has cracked
  mbdc:
    search: exhaustive
    request_lead_ms: 0.5      # dead-time compensation shorter than the 0.75 ms default
simulation:
  cycles: 20
  step_us: 10
  trace_interval_ms: 0.05
