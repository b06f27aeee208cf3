# W20 exhaust valve, 900 rpm, dp_evo 2.0 MPa, supply 25 MPa: the thesis's starting 3+3 bank,
# 3.1, 4.7 and 9.5 L/min at 0.5 MPa on both edges (not binary: 3.1 + 4.7 = 7.8 < 9.5), with the
# MBDC controller. Same supply and tank capacity, so closing is slower than opening.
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
  supply_bank:              # P->A: 3.1, 4.7, 9.5 L/min at 0.5 MPa
    coding: custom
    ratings_lpm: [3.1, 4.7, 9.5]
    rating_dp_mpa: 0.5
    delay_on_ms: 0.5
    transition_on_ms: 0.5
    delay_off_ms: 0.5
    transition_off_ms: 0.5
  tank_bank:                # A->T: 3.1, 4.7, 9.5 L/min at 0.5 MPa
    coding: custom
    ratings_lpm: [3.1, 4.7, 9.5]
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
    lift_fraction: 0.5
  mbc:
    # Tuned in closed loop at 900 rpm, dp_evo 2 MPa only (one row: the same gains at every lift
    # and speed). The thesis tank bank (17.3 L/min at 0.5 MPa in all) is as small as the supply
    # bank although the fall only has p_A ~ 6 to 9 MPa across it: the fall is flow-limited with
    # every tank valve open (closing ~14 ms).
    table:
      - [0.017, 900, 300, 400, 0.95, 1.0, 0.3]
    start_boost_lift_mm: 0.3  # fill chamber A (0.3 m/s request) until the valve has cracked
  mbdc:
    search: exhaustive
    request_lead_ms: 0.75
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
