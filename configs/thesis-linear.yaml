# Linear model "thesis-linear" (ehva-model.md §7): the lumped actuator (actuator + valve train
# as one mass) linearized at y = y_e, v = 0, with the proportional valve's spool dynamics in
# series. Read by `digihyd linearize` (plant/linear_analysis.h, LoadLinearModelParams).
# Values carry their unit in the key name, or may be given as a string with a unit ("25 MPa").
linear:
  # K_vPA from the P->A edge rating: 1.67e-3 m^3/s (= 100.2 L/min) at 3.5 MPa.
  rating_lpm: 100.2
  rating_dp_mpa: 3.5
  mass_kg: 2.7                  # m_vt = m_a + m_v
  bulk_modulus_mpa: 1200        # B_eff
  spring_stiffness_n_per_mm: 120  # k_s = 1.2e5 N/m (2 x 60 N/mm)
  dead_volume_a_l: 0.047        # V_A0 = 4.7e-5 m^3
  # r_vt: twice the nonlinear viscous sum, standing in for the valve's pressure-flow damping.
  viscous_damping_n_s_per_m: 330
  area_a_m2: 7.1e-4             # A_A
  spring_preload_n: 2000        # F_pre
  area_b_m2: 9.1e-5             # A_B, chamber B at the rail: p_B = p_P
  supply_pressure_mpa: 25       # p_P
  spool_natural_frequency_hz: 200   # omega_v = 2 pi 200 rad/s
  spool_damping_ratio: 0.5          # delta_v
  equilibrium_lift_mm: 0        # y_e: the operating point (on the seat, §7)
  analysis:
    target_gain_margin_db: 6    # the P gain leaves this gain margin (controllers.md §2)
    evaluation_frequency_hz: 25 # lift-curve fundamental at 900 rpm
    min_frequency_hz: 0.1       # Bode and search grid
    max_frequency_hz: 10000
    points_per_decade: 400
