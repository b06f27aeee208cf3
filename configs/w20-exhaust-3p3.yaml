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
  mbdc:
    search: exhaustive
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
