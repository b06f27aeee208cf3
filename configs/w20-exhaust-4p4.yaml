# W20 exhaust valve, 900 rpm, dp_evo 2.0 MPa, supply 25 MPa: binary-coded 4+4 on/off valve
# banks driven by the model-based digital controller (MBDC). The 3+3 configuration
# (w20-exhaust-3p3.yaml) with each bank's smallest valve halved and a fourth valve added (about
# the same capacity: 18.75 / 33.75 L/min at 0.5 MPa against 17.5 / 31.5), and its gain schedule
# with the 900 rpm rows and the 17 mm / 820 rpm rows re-tuned (history 8 and 9 below). A design
# alternative beside the shipped 3+3: it meets +-0.5 mm between the 3+3's grid nodes too, at the
# price of two more valves and twice the switching of the smallest ones.
#
# Why: at 400-650 rpm the 3+3's flank velocities (0.44-1.06 m/s) lie at the first steps of its
# velocity quantum (the 2.5 L/min valve passes about 0.33 m/s of A_A at 16 MPa), so the search
# alternates between neighbouring codes and every switch rings the lightly damped oil column
# (~300 Hz): the valve moves in hops (velocity ripple 0.23-0.34 m/s rms at 8.5 mm / 400-550 rpm,
# 0.10-0.13 m/s at 820-900 rpm) and its worst error sits at 0.5-0.65 mm wherever the table was not
# fitted to the exact point. Halving the quantum removes that (ripple 0.09-0.12 m/s at 450-550
# rpm): `--grid between` 109 (3+3) -> 154 of 159 within 0.5 mm (measured after the prediction fix
# of 2026-12-18, history 9).
#
# Closing is driven only by the return springs and the chamber-B force (p_rail * A_B), chamber A
# then sits at about 6 to 9 MPa, so the tank edge sees a much smaller pressure drop than the
# supply edge and needs about twice its capacity.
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
  supply_bank:              # P->A: 1.25, 2.5, 5, 10 L/min at 0.5 MPa
    coding: binary
    count: 4
    first_rating_lpm: 1.25
    rating_dp_mpa: 0.5
    delay_on_ms: 0.5
    transition_on_ms: 0.5
    delay_off_ms: 0.5
    transition_off_ms: 0.5
  tank_bank:                # A->T: 2.25, 4.5, 9, 18 L/min at 0.5 MPa
    coding: binary
    count: 4
    first_rating_lpm: 2.25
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
  # 8. 4+4 banks (this file): the 3+3 table of 7, then the 17 mm / 820 and 900 rpm rows and then
  #    the 900 rpm rows (each pass from the result of the one before) with
  #      digihyd tune --config FILE --grid FILE --budget 30 --cycles 20 --settled 10
  #    on their 3 points each: default grid 68 -> 75 -> 79 of 81 within 0.5 mm, between grid
  #    149 -> 149 -> 153 of 159, seating below 0.5 m/s everywhere on both (worst 0.356 m/s).
  #    The default point over 40 cycles: cycles 10-39 at most 0.497 mm (a 3-cycle pattern
  #    0.433 / 0.485 / 0.497 mm; the 3+3: 0.366 mm), seating at most 0.230 m/s.
  # 9. after the fix of the MBDC's dead-time prediction behind followed (closed-phase) commands
  #    (default grid 77 of 81, worst 0.88 mm at 17 / 900 / 2.8 / 22), the six 17 mm rows at 820
  #    and 900 rpm re-tuned as in 8: default grid 79 of 81 within 0.5 mm (worst 0.559 mm at
  #    17 / 900 / 2.8 / 22), every requirement at 71 of 81 (the others: closing 30-34 ms at
  #    17 / 820 / 0 and 12.5 / 900 / 1.4 / 22, opening 26-27 ms at 17 / 820 / 0 / 25 and
  #    17 / 900 / 1.4 / 28, 0.54-0.56 mm at 17 / 900 / 2.8 / 22-25); between grid 154 of 159
  #    (every requirement 141), seating below 0.5 m/s everywhere on both (worst 0.370 m/s); the
  #    default point's cycles 10-39 at most 0.442 mm, seating at most 0.294 m/s.
  # 10. with the tuner's duration term (J + 0.2 per ms of opening or closing beyond 14 ms), the
  #    nodes 17 / 820 / 0, 12.5 / 900 / 0, 12.5 / 900 / 1.4 and 17 / 900 / 1.4 re-tuned as in 8
  #    (12.5 / 900 / 0 kept its gains): default grid 79 of 81 within 0.5 mm, every requirement
  #    71 -> 78 of 81 (left: 17 / 900 / 2.8 / 22-25 at 0.54-0.56 mm, flow-limited, and
  #    12.5 / 900 / 0 / 28 in 3 of 10 cycles); between grid 154 of 159, every requirement 144;
  #    with the default noise 72 of 81; the default point's cycles 10-39 at most 0.422 mm,
  #    seating at most 0.345 m/s, closing at most 12.7 ms.
  schedule:
    # [lift_mm, rpm, dp_evo_mpa, kp_open, kp_close, kff_open, kff_close, start_velocity_m_s]
    - [8.5, 400, 0, 521.78, 330.41, 0.9, 0.85, 0.075]
    - [8.5, 400, 1.4, 585.29, 270.11, 0.82, 0.93, 0.09]
    - [8.5, 400, 2.8, 435.63, 262.61, 0.86, 0.83, 0.12]
    - [8.5, 820, 0, 450, 532.98, 0.9, 0.85, 0.264]
    - [8.5, 820, 1.4, 272.61, 633.91, 0.82, 0.93, 0.3168]
    - [8.5, 820, 2.8, 286.02, 456.08, 0.8, 0.8545, 0.4224]
    - [8.5, 900, 0, 392.95, 371.5, 0.98, 0.85, 0.3]
    - [8.5, 900, 1.4, 722.74, 351.19, 0.86, 0.86, 0.36]
    - [8.5, 900, 2.8, 545.56, 313.83, 0.8962, 0.8619, 0.405]
    - [12.5, 400, 0, 395.93, 417.69, 0.924, 0.9387, 0.09375]
    - [12.5, 400, 1.4, 448.57, 433.13, 0.74, 1.08, 0.09]
    - [12.5, 400, 2.8, 533.5, 441.05, 0.7175, 1.051, 0.1613]
    - [12.5, 820, 0, 288.38, 469.62, 0.9, 0.85, 0.264]
    - [12.5, 820, 1.4, 175.47, 487.57, 0.9, 0.85, 0.3168]
    - [12.5, 820, 2.8, 51.382, 347.9, 0.9, 0.85, 0.4224]
    - [12.5, 900, 0, 132.44, 325.8, 0.9512, 0.8406, 0.3]
    - [12.5, 900, 1.4, 194.64, 307.99, 0.88, 0.88, 0.36]
    - [12.5, 900, 2.8, 104.56, 569.63, 0.8488, 0.545, 0.48]
    - [17, 400, 0, 633.84, 310.89, 0.9, 0.85, 0.075]
    - [17, 400, 1.4, 555.88, 540, 0.9, 0.85, 0.15]
    - [17, 400, 2.8, 398.38, 354.49, 0.7798, 0.815, 0.2301]
    - [17, 820, 0, 312.66, 283.06, 0.9, 0.85, 0.264]
    - [17, 820, 1.4, 185.68, 328.88, 0.9, 0.85, 0.528]
    - [17, 820, 2.8, 58.935, 292.51, 0.9, 0.85, 0.528]
    - [17, 900, 0, 357.78, 261.38, 0.84, 0.89, 0.3]
    - [17, 900, 1.4, 309.84, 206.18, 0.825, 0.89, 0.6]
    - [17, 900, 2.8, 460.83, 184.27, 0.9, 0.9, 0.6]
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
