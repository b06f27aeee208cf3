#pragma once
// One run, composed from one YAML file (ehva-model.md §10): every folder's loader reads its
// sections, then the root is closed with Finish() so that any unknown key is an error.
//
//   faults:     sim/fault_injection.h
//   valves:     kind: proportional | banks   (read here; the rest by plant/ and valvebank/)
//   simulation: cycles, integrator (fast | reference), step_us (reference), fast_max_step_us,
//               fast_relative_tolerance, fast_position_tolerance_um, trace_interval_ms,
//               settled_cycles, position_noise_um, pressure_noise_kpa, seed,
//               seated_delay_deg: 10   the closed phase is judged from close end + this
//               seated_lift_um: 20     GEV lift up to which the valve counts as seated
//   noise:      sensor noise, cylinder-pressure and supply variation (sim/variability.h)

#include <cstdint>
#include <string>
#include <vector>

#include "core/config_overrides.h"
#include "core/cylinder_pressure.h"
#include "core/lift_profile.h"
#include "core/run_sections.h"
#include "mbdc/controller_config.h"
#include "plant/plant_integrator.h"
#include "plant/plant_params.h"
#include "sim/cycle_metrics.h"
#include "sim/variability.h"
#include "sim/fault_injection.h"
#include "valvebank/bank_config.h"

namespace digihyd {

struct SimulationParams {
  int cycles = 3;
  double step_s = 10e-6;  // plant integration step of the reference method (RK4)
  // integrator: fast (default, adaptive Rosenbrock-W) | reference (fixed-step RK4 at step_us);
  // fast_max_step_us, fast_relative_tolerance, fast_position_tolerance_um tune the fast one.
  IntegratorSettings integrator;
  double trace_interval_s = 0.1e-3;
  int settled_cycles = 5;  // "settled" statistics over the last K cycles
  // Sensor noise (seeded): LVDT position and the three pressure transducers, 1 sigma.
  double position_noise_m = 0.0;
  double pressure_noise_pa = 0.0;
  std::uint64_t seed = 1;
  CycleMetricsOptions metrics;  // seated_delay_deg, seated_lift_m from the file
};

struct RunConfig {
  std::string source;     // file the run came from
  std::string yaml_text;  // its text, echoed into summary.json
  PlantParams plant;
  EngineConfig engine;
  LiftProfile profile;
  CylinderPressureTable cylinder_pressure;
  ValveBanksConfig banks;  // used when plant.valve_kind == kBanks
  ControllerConfig controller;
  SimulationParams simulation;
  VariabilityParams noise;  // the `noise` section (sim/variability.h)
  FaultsConfig faults;  // the `faults:` list (sim/fault_injection.h)
};

// Throws ConfigError / InputError for any bad input.
RunConfig LoadRunConfig(const std::string& path);
RunConfig ParseRunConfig(const std::string& yaml_text, const std::string& name);
// `yaml_text` with `overrides` applied (core/config_overrides.h), read by the same strict loader.
// `name` is the base's file (relative table files resolve against it). An error about an
// overridden key, including an unknown one, names the override: "override 'engine.rpmm=400':
// unknown key 'engine.rpmm' (expected one of: ...)". An error in the base itself keeps its file
// and line; any other names the file "with overrides ...". source and yaml_text of the result
// are `name` and the overridden text.
RunConfig ParseRunConfig(const std::string& yaml_text, const std::string& name,
                         const std::vector<ConfigOverride>& overrides);

}  // namespace digihyd
