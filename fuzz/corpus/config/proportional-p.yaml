engine: {rpm: "600 rpm", bore_m: 0.2}
profile: {kind: polynomial, open_start_deg: 100, open_end_deg: 180, close_start_deg: 280, close_end_deg: 360, max_lift_mm: "12 mm"}
load: {kind: constant, dp_mpa: -0.2}
valves: {kind: proportional}
controller:
  kind: p
  period_ms: 0.1
  p: {kp_open_per_m: 80, close_factor: 1.5}
  advance: {open_ms: 2, close_ms: 2, adapt: false}
