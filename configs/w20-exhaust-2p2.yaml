# W20 exhaust valve, 900 rpm, dp_evo 2.0 MPa, supply 25 MPa: binary-coded 2+2 banks with about
# the total capacity of the default 3+3 (P->A 5.8 + 11.7, A->T 10.5 + 21 L/min at 0.5 MPa),
# MBDC controller. Four flow states per edge instead of eight.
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
  supply_bank:              # P->A: 5.8, 11.7 L/min at 0.5 MPa
    coding: custom
    ratings_lpm: [5.8, 11.7]
    rating_dp_mpa: 0.5
    delay_on_ms: 0.5
    transition_on_ms: 0.5
    delay_off_ms: 0.5
    transition_off_ms: 0.5
  tank_bank:                # A->T: 10.5, 21 L/min at 0.5 MPa
    coding: custom
    ratings_lpm: [10.5, 21]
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
    lift_fraction: 0.3
  mbc:
    # Tuned in closed loop at 900 rpm, dp_evo 2 MPa only (one row: the same gains at every lift
    # and speed). The 2+2 banks are coarse: the smallest tank valve (10.5 L/min at 0.5 MPa)
    # passes ~1 m/s of actuator velocity at p_A ~ 10 MPa, so the end of the fall (and the
    # seating) is set by flow resolution; a high Kp only adds chatter.
    table:
      - [0.017, 900, 200, 300, 0.95, 1.0, 0.6]
    start_boost_lift_mm: 0.3  # fill chamber A (0.6 m/s request) until the valve has cracked
  mbdc:
    search: exhaustive
    request_lead_ms: 0.5
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
