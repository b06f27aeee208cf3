profile: {kind: table, theta_deg: [100, 150, 200, 300, 380], lift_mm: [0, 8, 17, 8, 0], interpolation: linear}
load: {kind: table, theta_deg: [0, 360, 719], p_cyl_mpa: [0.3, 2.5, 0.3]}
supply: {supply_pressure_mpa: "250 bar"}
valves:
  kind: banks
  supply_bank: {coding: custom, ratings_lpm: [3, "6 L/min", 12], ramp: smooth, leakage_lpm_per_mpa: 0.01}
  tank_bank: {coding: fibonacci, count: 4, fibonacci_variant: one_one}
  faults: [{edge: supply, valve: 2, kind: degraded, factor: 0.5, at_s: 0.1}, {edge: tank, valve: 1, kind: stuck_open}]
controller: {kind: mbdc, computation_delay: true, mbdc: {search: sorted}}
simulation: {cycles: 2, step_us: "5 us", seed: 3, position_noise_um: 1}
