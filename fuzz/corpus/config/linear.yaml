linear:
  mass_kg: 2.5
  bulk_modulus_mpa: 1200
  supply_pressure_mpa: 25
  equilibrium_lift_mm: 5
  analysis: {target_gain_margin_db: 6, evaluation_frequency_hz: 25, points_per_decade: 50}
