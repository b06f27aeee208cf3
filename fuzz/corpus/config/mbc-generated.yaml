load: {kind: generated, dp_evo_mpa: 1.5, evo_deg: 110, peak_deg: 10, table_step_deg: 1}
valves: {kind: proportional}
controller:
  kind: mbc
  mbc:
    table:
      - [0.017, 900, 300, 200, 0.7, 0.8, 0.6]
      - [0.010, 600, 250, 200, 0.7, 0.8, 0.6]
plant: {}
