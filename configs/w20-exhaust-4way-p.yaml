# W20 exhaust valve, 900 rpm, dp_evo 2.0 MPa, supply 25 MPa: 4-way circuit without return
# spring (plant_params.h CircuitParams). One spool, four edges: x > 0 opens P->A and B->T
# (opening), x < 0 opens A->T and P->B (closing: chamber B pulls the valve shut). Without a
# spring nothing holds the valve train on the actuator, so the two are one rigid body (plant
# mode lumped). Chamber B is a node of its own, fed through its line; its annulus is enlarged
# from the 3-way's 9.1e-5 m^2 so that p_B A_B (6.2 kN at 25 MPa) closes about as fast as the
# 3-way's spring plus annulus (4.3 .. 6.3 kN). Same P controller as w20-exhaust-p.yaml.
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
plant:
  mode: lumped
  circuit: 4way
  return_spring: false
  area_a_m2: 7.07e-4
  area_b_m2: 2.5e-4
  chamber_b_dead_volume_l: 0.02
  pipes:
    chamber_b_line: {diameter_mm: 10, length_m: 0.2, relative_roughness: 1.0e-5}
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
  kind: p
  period_ms: 0.2
  p:
    kp_open_per_m: 76.3
    close_factor: 1.6
  advance:
    open_ms: 2.65
    close_ms: 2.5
    adapt: true
    gain: 0.5
simulation:
  cycles: 5
  step_us: 10
  trace_interval_ms: 0.05
