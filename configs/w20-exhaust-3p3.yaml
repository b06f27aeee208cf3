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
  mbc:
    # Tuned in closed loop at 900 rpm, dp_evo 2 MPa only (one row: the same gains at every lift
    # and speed). Kp 650/300 1/s: the dwell dead band of the smallest valve (~0.35 m/s of
    # velocity at the dwell pressure drop) is then about +-0.3 mm; Kff 0.9/0.85 below 1: the
    # chamber's compression volume (0.055 mm of stroke per MPa of p_A) comes back out as p_A
    # falls after the gas force collapses, so the feedforward flow is trimmed.
    # 400 rpm: the same gains with a lower start velocity (the closed phase pre-fills chamber A,
    # and at 0.6 m/s the boost overshoots the slower rise: 30 cycles at 400 rpm, settled max
    # 1.81 mm with one row, 1.19 mm with this one; 1.40 mm before the closed phase). The other
    # gains at 400 rpm are not tuned yet.
    table:
      - [0.017, 900, 650, 300, 0.9, 0.85, 0.6]
      - [0.017, 400, 650, 300, 0.9, 0.85, 0.15]
    start_boost_lift_mm: 0.3  # fill chamber A (0.6 m/s request) until the valve has cracked
  mbdc:
    search: exhaustive
    request_lead_ms: 0.5      # dead-time compensation shorter than the 0.75 ms default
simulation:
  cycles: 20
  step_us: 10
  trace_interval_ms: 0.05
