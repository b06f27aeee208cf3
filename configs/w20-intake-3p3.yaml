# W20 intake valve, 900 rpm, supply 25 MPa: binary-coded 3+3 banks with MBDC (the default
# exhaust bank). Intake profile 340-420 deg opening, dwell to 520, closing 520-600, 17 mm.
# Charge air (0.9 MPa absolute) is above the cylinder pressure around gas-exchange TDC: a
# differential of -0.75 MPa on two 57.7 mm poppets, about 3.9 kN trying to open the valve,
# taken as constant over the cycle (a conservative simplification). The Miller-variant
# springs (2 x 100 N/mm, 2 x 3000 N) hold the valve shut against it.
#
# Sized by hand for this case: closing is driven only by the return springs and the chamber-B
# force (p_rail * A_B), chamber A then sits at about 6 to 9 MPa, so the tank edge sees a much
# smaller pressure drop than the supply edge and needs about twice its capacity.
engine:
  rpm: 900
profile:
  kind: polynomial
  open_start_deg: 340
  open_end_deg: 420
  close_start_deg: 520
  close_end_deg: 600
  max_lift_mm: 17
load:
  kind: constant
  port_pressure_mpa: 0.9
  dp_mpa: -0.75
plant:
  poppet_diameter_mm: 57.7
  spring_stiffness_n_per_mm: 200
  spring_preload_n: 6000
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
    lift_fraction: 0.3
  mbc:
    # Tuned in closed loop at 900 rpm only (one row: the same gains at every lift and speed).
    # No start boost: the charge air already pushes the valve open (no gas force to overcome).
    table:
      - [0.017, 900, 300, 400, 0.95, 0.9, 0.3]
  closed_phase:
    # No start boost here: pre-fill closer to the cracking pressure than the default 0.5
    # (40 cycles at 900 rpm: settled max 0.55 / 0.77 mm mean / worst; 0.76 / 1.02 at 0.5).
    prefill_fraction: 0.7
  mbdc:
    search: exhaustive
    request_lead_ms: 0.3
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
