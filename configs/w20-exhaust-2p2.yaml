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
  mbdc:
    search: exhaustive
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
