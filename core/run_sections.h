#pragma once
// Loaders for the run-configuration sections owned by core/ (ehva-model.md §10,
// notes/config-schema.md). Each takes its section (root.Section("engine"), ...), reads and
// validates every key of it whatever the `kind`, and throws ConfigError naming file, line and key.
// Absent keys take the "w20-exhaust" defaults.
//
//   engine:  rpm, bore_m, stroke_m, rod_length_m, valve_clearance_at_tdc_mm, safety_zone_mm
//   profile: kind: polynomial | table
//            polynomial: open_start_deg, open_end_deg, close_start_deg, close_end_deg,
//                        max_lift_mm                    (default 110/190/290/370 deg, 17 mm)
//            table:      theta_deg: [...], lift_mm: [...]   or   table_file: lift.csv
//                        (CSV columns theta_deg and lift_mm or lift_m; path relative to the
//                        YAML file), interpolation: linear | monotone_cubic (default)
//   load:    kind: generated | table | constant | none        (default generated)
//            generated:  dp_evo_mpa (2.0), port_pressure_mpa (0.3, absolute), evo_deg (the
//                        profile's open start), polytropic_exponent (1.35),
//                        decay_constant_deg (20), peak_deg (10), compression_ratio (15),
//                        table_step_deg (0.5), combustion_duration_deg (20),
//                        compression_start_deg (540)
//            table:      theta_deg: [...], p_cyl_mpa: [...] (absolute)   or   table_file:
//                        p_cyl.csv (columns theta_deg and p_cyl_mpa or p_cyl_pa)
//            constant:   dp_mpa: p_cyl - p_port at every angle (default 0)
//            none:       p_cyl = p_port (no gas force)
//   Intake valves: kind generated with evo_deg = the intake opening, port_pressure_mpa = the
//   charge-air pressure and a negative dp_evo_mpa (down to about -0.75 MPa, with
//   port_pressure_mpa + dp_evo_mpa > 0), or kind constant with a negative dp_mpa.

#include "core/config.h"
#include "core/crank_angle.h"
#include "core/cylinder_pressure.h"
#include "core/lift_profile.h"

namespace digihyd {

struct EngineConfig {
  double rpm = 900.0;
  EngineGeometry geometry;
};

EngineConfig LoadEngineSection(const ConfigNode& engine_section);
LiftProfile LoadProfileSection(const ConfigNode& profile_section);
// `default_evo_deg`: the opening angle used when `evo_deg` is absent (the profile's open start).
CylinderPressureTable LoadLoadSection(const ConfigNode& load_section,
                                      const EngineGeometry& geometry, double default_evo_deg);

}  // namespace digihyd
