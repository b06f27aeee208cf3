#include "sim/run_config.h"

#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "core/units.h"
#include "plant/plant_config.h"

namespace digihyd {

namespace {

SimulationParams LoadSimulationSection(const ConfigNode& s) {
  SimulationParams p;
  p.cycles = s.Integer("cycles", p.cycles, 1, 100000);
  p.step_s = s.Number("step_us", p.step_s * 1e6, {0.01, 100.0}) * 1e-6;
  const std::string kind = s.Choice("integrator", "fast", {"fast", "reference"});
  p.integrator.kind = kind == "reference" ? IntegratorKind::kReference : IntegratorKind::kFast;
  p.integrator.reference_step_s = p.step_s;
  p.integrator.fast_max_step_s =
      s.Number("fast_max_step_us", p.integrator.fast_max_step_s * 1e6, {0.1, 1000.0}) * 1e-6;
  p.integrator.fast_relative_tolerance =
      s.Number("fast_relative_tolerance", p.integrator.fast_relative_tolerance, {1e-9, 0.1});
  p.integrator.fast_position_tolerance_m =
      s.Number("fast_position_tolerance_um", p.integrator.fast_position_tolerance_m * 1e6,
               {1e-6, 100.0}) *
      1e-6;
  p.trace_interval_s =
      s.Number("trace_interval_ms", p.trace_interval_s * 1e3, {0.001, 100.0}) * 1e-3;
  p.settled_cycles = s.Integer("settled_cycles", p.settled_cycles, 1, 100000);
  p.position_noise_m = s.Number("position_noise_um", 0.0, Range::NonNegative()) * 1e-6;
  p.pressure_noise_pa = s.Number("pressure_noise_kpa", 0.0, Range::NonNegative()) * 1e3;
  p.seed = static_cast<std::uint64_t>(s.Integer("seed", 1, 0, 2147483647));
  p.metrics.seated_delay_deg =
      s.Number("seated_delay_deg", p.metrics.seated_delay_deg, {0.0, 360.0});
  p.metrics.seated_lift_m =
      s.Number("seated_lift_um", p.metrics.seated_lift_m * 1e6, {0.0, 1000.0}) * 1e-6;
  return p;
}

RunConfig Compose(const ConfigNode& root, const std::string& source, std::string text) {
  RunConfig c{source,
              std::move(text),
              LoadPlantParams(root),
              LoadEngineSection(root.Section("engine")),
              LoadProfileSection(root.Section("profile")),
              CylinderPressureTable::NoLoad(units::kAtmosphericPa),
              LoadValveBanks(root),
              LoadControllerConfig(root),
              LoadSimulationSection(root.Section("simulation")),
              VariabilityParams{},
              FaultsConfig{}};
  const ConfigNode valves = root.Section("valves");
  const std::string kind = valves.Choice("kind", "proportional", {"proportional", "banks"});
  c.plant.valve_kind = kind == "banks" ? ValveKind::kBanks : ValveKind::kProportional;
  c.cylinder_pressure =
      LoadLoadSection(root.Section("load"), c.engine.geometry, c.profile.OpenStartDeg());
  c.noise = LoadNoiseSection(root.Section("noise"), c.simulation.position_noise_m,
                             c.simulation.pressure_noise_pa, c.simulation.seed);
  const bool banks = c.plant.valve_kind == ValveKind::kBanks;
  c.faults =
      LoadFaultsSection(root, banks ? static_cast<int>(c.banks.supply_bank.valves.size()) : 0,
                        banks ? static_cast<int>(c.banks.tank_bank.valves.size()) : 0);
  if (c.simulation.step_s > c.controller.period_s) {
    root.Section("simulation").Fail("step_us", "a plant step no longer than the control period");
  }
  root.Finish();
  return c;
}

}  // namespace

RunConfig LoadRunConfig(const std::string& path) {
  const ConfigNode root = ConfigNode::LoadFile(path);
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return Compose(root, path, ss.str());
}

RunConfig ParseRunConfig(const std::string& yaml_text, const std::string& name) {
  return Compose(ConfigNode::FromString(yaml_text, name), name, yaml_text);
}

RunConfig ParseRunConfig(const std::string& yaml_text, const std::string& name,
                         const std::vector<ConfigOverride>& overrides) {
  if (overrides.empty()) return ParseRunConfig(yaml_text, name);
  const std::string text = ApplyConfigOverrides(yaml_text, overrides, name);
  std::string what;
  try {
    return ParseRunConfig(text, name);
  } catch (const ConfigError& e) {
    // The line numbers are those of the re-emitted text: say what the error is about instead.
    what = e.what();
    const std::string location = fmt::format("{}:{}: ", e.file(), e.line());
    const std::string file_only = e.file() + ": ";
    if (what.rfind(location, 0) == 0) what = what.substr(location.size());
    if (what.rfind(file_only, 0) == 0) what = what.substr(file_only.size());
    for (const ConfigOverride& o : overrides) {
      if (OverrideConcernsKey(o, e.key())) throw ConfigOverrideError(o, what);
    }
  } catch (const InputError& e) {
    what = e.what();
  }
  ParseRunConfig(yaml_text, name);  // an error of the base throws with its own line
  std::string list;
  for (const ConfigOverride& o : overrides) list += (list.empty() ? "" : ", ") + o.Text();
  throw InputError(fmt::format("{} with overrides {}: {}", name, list, what));
}

}  // namespace digihyd
