#include "sim/run_config.h"

#include <fstream>
#include <sstream>

#include "core/units.h"
#include "plant/plant_config.h"

namespace digihyd {

namespace {

SimulationParams LoadSimulationSection(const ConfigNode& s) {
  SimulationParams p;
  p.cycles = s.Integer("cycles", p.cycles, 1, 100000);
  p.step_s = s.Number("step_us", p.step_s * 1e6, {0.01, 100.0}) * 1e-6;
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
              LoadSimulationSection(root.Section("simulation"))};
  const ConfigNode valves = root.Section("valves");
  const std::string kind = valves.Choice("kind", "proportional", {"proportional", "banks"});
  c.plant.valve_kind = kind == "banks" ? ValveKind::kBanks : ValveKind::kProportional;
  c.cylinder_pressure =
      LoadLoadSection(root.Section("load"), c.engine.geometry, c.profile.OpenStartDeg());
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

}  // namespace digihyd
