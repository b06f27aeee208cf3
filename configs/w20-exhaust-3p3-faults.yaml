# The default case (w20-exhaust-3p3.yaml: W20 exhaust, 900 rpm, dp_evo 2.0 MPa, 25 MPa, binary
# 3+3 banks under MBDC; the banks are the default ones) with the safety supervisor on and a
# fault injected: the lift demand runs 40 deg CA late from cycle 2, which would close the valve
# into the piston at gas-exchange TDC. The supervisor clips the reference to the piston curve
# less the safety zone (controllers.md §7). Swap in any of the commented faults; every fault
# and every supervisor trigger and action is an event in summary.json and on the console.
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
controller:
  kind: mbdc
  period_ms: 0.2
  advance: {open_ms: 1.0, close_ms: 1.0, adapt: true, gain: 0.5, lift_fraction: 0.3}
  mbc:
    table:
      - [0.017, 900, 650, 300, 0.9, 0.85, 0.6]
      - [0.017, 400, 650, 300, 0.9, 0.85, 0.15]
    start_boost_lift_mm: 0.3
  mbdc:
    search: exhaustive
    request_lead_ms: 0.5
  supervisor:
    enabled: true
    startup_strokes: 1          # the first event at half lift
    startup_lift_fraction: 0.5
faults:
  - {kind: late_piston, delay_deg: 40, cycle: 2, crank_deg: 0}
  # - {kind: valve_stuck_open, edge: supply, valve: 3, told: true, cycle: 2, crank_deg: 200}
  # - {kind: valve_stuck_closed, edge: tank, valve: 3, told: false, cycle: 2, crank_deg: 0}
  # - {kind: position_frozen, cycle: 2, crank_deg: 140}
  # - {kind: position_offset, offset_mm: 3, cycle: 2, crank_deg: 250}
  # - {kind: position_dropout, value_mm: -10, cycle: 2, crank_deg: 250}
  # - {kind: crank_loss, cycle: 2, crank_deg: 250}
  # - {kind: supply_drop, drop_mpa: 12, cycle: 2, crank_deg: 0}
simulation:
  cycles: 6
  trace_interval_ms: 0.05
