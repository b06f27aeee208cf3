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
    lift_fraction: 0.5      # lag measured at 50 % lift (at 30 % the default point's closing
                            # start lagged 0.506 mm in 11 of cycles 10-40 with this table)
  # Gain schedule over lift x rpm x dp_evo (mbdc/gain_schedule.h), on the default grid (81
  # points; each node tuned on its 3 supply pressures; supply pressure is not a key: the
  # controller's flow model uses the measured p_S). History:
  # 1. from the former hand table (Kp 650/300, Kff 0.9/0.85, start velocity 0.6 m/s at 900 rpm,
  #    0.15 at 400 rpm, tuned at 17 mm / 900 rpm / dp_evo 2 MPa only), without pressure damping:
  #      digihyd tune --config configs/w20-exhaust-3p3.yaml --grid default --budget 20 --cycles 16 --settled 8
  #    and a second pass from its result with --budget 12;
  # 2. with the pressure damping below, a coordinate search over structured factors of that
  #    table, each judged by `digihyd tune --evaluate --grid default` (27 runs): start velocity
  #    x0.5 at dp_evo 0, x0.6 at 1.4, x0.8 at 2.8 (17 mm at dp_evo > 0 kept), Kp open x0.75,
  #    Kp close x1.25 (x1.35 and Kff close 0.9 at 17 mm / 900 rpm / dp_evo > 0);
  # 3. from that table, three passes (each from the result of the one before) of
  #      digihyd tune --config configs/w20-exhaust-3p3.yaml --grid default --budget 10 --cycles 14 --settled 7
  # 4. with the landing below on, the 400 rpm rows only, three passes (each from the result of
  #    the one before; a fourth changed four rows and no count) of
  #      digihyd tune --config configs/w20-exhaust-3p3.yaml --grid FILE --budget 20 --cycles 14 --settled 7
  #    (FILE: the 27 points of the default grid at 400 rpm), then the row 12.5 mm / 400 rpm /
  #    dp_evo 2.8 with --budget 60 on its 3 points (0.55 -> 0.48 mm at 22 MPa). (The same run
  #    took 12.5 mm / 900 rpm / dp_evo 2.8 from 0.64 to 0.39-0.45 mm over 14 cycles, but one
  #    cycle of 40 at 22 MPa then reached 0.78 mm: not kept.)
  # 5. rows 12.5 mm / 400 rpm / dp_evo 0 and 2.8 with --budget 60 (14 cycles, 7 settled) on their
  #    3 points each, and 12.5 mm / 900 rpm / dp_evo 2.8 with --budget 50 --cycles 30 --settled 20
  #    on its 3 points (the longer run keeps late-cycle spikes out): default grid 70 -> 74 of 81
  #    within 0.5 mm; 12.5 / 900 / 2.8 at most 0.42 mm over cycles 11-40 at each supply pressure.
  # 6. rows 12.5 mm / 400 rpm / dp_evo 2.8 and 17 mm / 400 rpm / dp_evo 2.8 from that table with
  #    --budget 60 --cycles 20 --settled 10 on their 3 points each: 74 -> 76 of 81. (The same run
  #    took 8.5 mm / 820 rpm / dp_evo 0 and 2.8 below 0.5 mm too, but their closing then took
  #    30-31 ms in some cycles, 11.5-13 ms before.) Those two rows from that run with one gain
  #    set back by hand, judged on their 3 points: dp_evo 2.8 with Kff open 0.8 (tuned 0.72,
  #    was 0.9), dp_evo 0 with Kp open 450 (tuned 389, was 506) and the old start velocity:
  #    76 -> 78 of 81, closing 11.6-13.1 ms on the grid. Then 17 mm / 400 rpm / dp_evo 2.8 from
  #    that table with --budget 80 --cycles 20 --settled 10 on its 3 points: 78 -> 79 of 81
  #    (0.549 -> 0.456 mm at 28 MPa; at most 0.456 mm over cycles 11-40).
  # 7. after the integrator's rounding-level changes (the speed work) two points seated at
  #    0.514-0.517 m/s: 12.5 mm / 900 rpm / dp_evo 2.8 re-tuned as in 5 (--budget 50 --cycles 30
  #    --settled 20; at most 0.458 mm, seating 0.446 m/s over cycles 11-40), and 17 mm / 400 rpm /
  #    dp_evo 1.4 with Kp close 540 by hand (a scan of 540-760 on its 3 points; the tuner's row
  #    gave 0.524 mm at 28 MPa; at most 0.494 mm, seating 0.430 m/s over cycles 11-40): default
  #    grid 79 of 81 within 0.5 mm, seating below 0.5 m/s at 81 of 81 (worst 0.446 m/s).
  # 8. after the fix of the dead-time prediction's stale valve paths behind a followed (closed-
  #    phase) command (the 400 rpm rows had been tuned on it: 26 -> 12 of 27 with the fix), the
  #    nine 400 rpm rows re-tuned in one pass on their 27 points:
  #      digihyd tune --config configs/w20-exhaust-3p3.yaml --grid FILE --budget 40 --cycles 20 --settled 10
  #    default grid 79 of 81 within 0.5 mm, seating < 0.5 m/s at 81 of 81 (worst 0.471),
  #    between the nodes (--grid between) 85 -> 109 of 159; the 400 rpm points over 40 cycles
  #    (30 judged) 26 of 27 (worst 0.507 mm); the default point's cycles 10-39 <= 0.366 mm.
  schedule:
    # [lift_mm, rpm, dp_evo_mpa, kp_open, kp_close, kff_open, kff_close, start_velocity_m_s]
    - [8.5, 400, 0, 606.22, 306.54, 0.86, 0.91, 0.075]
    - [8.5, 400, 1.4, 654.98, 307.99, 0.83, 0.945, 0.09]
    - [8.5, 400, 2.8, 898.76, 294.91, 0.99, 0.76, 0.12]
    - [8.5, 820, 0, 450, 532.98, 0.9, 0.85, 0.264]
    - [8.5, 820, 1.4, 272.61, 633.91, 0.82, 0.93, 0.3168]
    - [8.5, 820, 2.8, 286.02, 456.08, 0.8, 0.8545, 0.4224]
    - [8.5, 900, 0, 280.39, 393, 0.9, 0.85, 0.3]
    - [8.5, 900, 1.4, 588.04, 257.74, 0.9, 0.85, 0.36]
    - [8.5, 900, 2.8, 469.57, 291.15, 0.9, 0.85, 0.48]
    - [12.5, 400, 0, 576.07, 359.51, 0.9303, 0.9806, 0.09375]
    - [12.5, 400, 1.4, 628.64, 401.83, 0.9, 0.98, 0.09]
    - [12.5, 400, 2.8, 727.79, 299.25, 0.7175, 0.971, 0.1613]
    - [12.5, 820, 0, 288.38, 469.62, 0.9, 0.85, 0.264]
    - [12.5, 820, 1.4, 175.47, 487.57, 0.9, 0.85, 0.3168]
    - [12.5, 820, 2.8, 51.382, 347.9, 0.9, 0.85, 0.4224]
    - [12.5, 900, 0, 178.78, 280.42, 0.98, 0.85, 0.3]
    - [12.5, 900, 1.4, 187.48, 338.26, 0.9, 0.85, 0.36]
    - [12.5, 900, 2.8, 118.39, 577.7, 0.8588, 0.5, 0.48]
    - [17, 400, 0, 636.82, 302.27, 1.12, 0.89, 0.075]
    - [17, 400, 1.4, 750.36, 728.92, 0.9, 0.85, 0.15]
    - [17, 400, 2.8, 601.79, 328.88, 0.8598, 0.855, 0.2489]
    - [17, 820, 0, 263.81, 346.27, 0.9, 0.85, 0.264]
    - [17, 820, 1.4, 200.14, 283.07, 0.9, 0.85, 0.528]
    - [17, 820, 2.8, 147.01, 277.81, 0.9, 0.85, 0.528]
    - [17, 900, 0, 299.4, 368.03, 0.9, 0.85, 0.3]
    - [17, 900, 1.4, 245.89, 193.11, 0.9, 0.9, 0.6]
    - [17, 900, 2.8, 566.39, 191.31, 0.9, 0.9, 0.6]
  mbc:
    start_boost_lift_mm: 0.3  # fill chamber A (0.6 m/s request) until the valve has cracked
  mbdc:
    search: exhaustive
    request_lead_ms: 0.5      # dead-time compensation shorter than the 0.75 ms default
    # Landing (mbdc_controller.h): in the closing tail below 1 mm the smallest tank valve stays
    # open where the search would lock chamber A; at 400 rpm the valve otherwise stopped on the
    # locked oil, rebounded 0.2-0.4 mm and fell onto the seat through the vent at 0.55-0.74 m/s
    # (default grid: seating below 0.5 m/s at 13 of the 27 400 rpm points, 27 of 27 with it).
    # Full at 400 rpm, tapered to none at 820 rpm (there it cost 0.1-0.3 mm of tracking).
    landing_lift_mm: 1.0
    landing_full_rpm: 400
    landing_off_rpm: 820
    # Dynamic pressure feedback (mbdc/pressure_damping.h): damps the oil-column resonance that
    # otherwise rings through the dwell at 400 rpm (2.7 -> 0.5 mm at 17 mm / dp_evo 1.4 / 28 MPa).
    pressure_damping_m_s_per_mpa: 0.04
    pressure_damping_time_ms: 3
simulation:
  cycles: 20
  step_us: 10
  trace_interval_ms: 0.05
