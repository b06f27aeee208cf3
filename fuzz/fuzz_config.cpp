// libFuzzer target: the YAML run configuration (every section: plant, supply, engine, load,
// profile, valves, controller, simulation), the `linear` section, and the models a loaded
// configuration builds (plant, valve banks, controller), which validate the parameters.
// Bad input must end in an InputError; anything else (crash, sanitizer report, other
// exception, hang) is a bug.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "core/config.h"
#include "mbdc/controller_config.h"
#include "plant/actuator_plant.h"
#include "plant/linear_analysis.h"
#include "sim/run_config.h"
#include "valvebank/valve_bank.h"

namespace {

void BuildModels(const digihyd::RunConfig& cfg) {
  const digihyd::ActuatorPlant plant(cfg.plant, cfg.cylinder_pressure);
  digihyd::ControllerContext context;
  context.area_a_m2 = cfg.plant.geometry.area_a_m2;
  context.transition_dp_pa = cfg.plant.oil.orifice_transition_pa;
  context.proportional_k = cfg.plant.proportional_valve.FlowCoefficient();
  std::optional<digihyd::ValveBank> supply, tank;
  if (cfg.plant.valve_kind == digihyd::ValveKind::kBanks) {
    supply.emplace(cfg.banks.supply_bank);
    tank.emplace(cfg.banks.tank_bank);
    context.supply_bank = &*supply;
    context.tank_bank = &*tank;
  }
  digihyd::MakeController(cfg.controller, context);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    BuildModels(digihyd::ParseRunConfig(text, "fuzz.yaml"));
  } catch (const digihyd::InputError&) {
  }
  // The `linear` loader parses the text again; only for texts that could hold the section
  // (the YAML parse is most of the cost of an input).
  if (text.find("linear") == std::string::npos) return 0;
  try {
    const digihyd::ConfigNode root = digihyd::ConfigNode::FromString(text, "fuzz.yaml");
    const digihyd::ConfigNode linear = root.Section("linear");
    digihyd::LoadLinearModelParams(linear);
    digihyd::LoadLinearAnalysisOptions(linear);
    root.Finish();
  } catch (const digihyd::InputError&) {
  }
  return 0;
}
