// Built against an installed digihyd: the default plant, 3+3 banks and MBDC from a shipped
// configuration, one controller step, two closed-loop cycles, and checks of the summary.
// Exit status 0 when every check holds; otherwise the failed checks on stderr and status 1.

#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

#include "core/version.h"
#include "mbdc/controller_config.h"
#include "plant/actuator_plant.h"
#include "sim/closed_loop.h"
#include "sim/run_config.h"
#include "sim/run_output.h"
#include "valvebank/valve_bank.h"

namespace {

int failures = 0;

void Check(bool ok, const std::string& what) {
  if (!ok) {
    std::fprintf(stderr, "consumer: check failed: %s\n", what.c_str());
    ++failures;
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string config =
      argc > 1 ? argv[1] : std::string(DIGIHYD_CONFIG_DIR) + "/w20-exhaust-3p3.yaml";
  const digihyd::RunConfig cfg = digihyd::LoadRunConfig(config);

  // The pieces a rig controller or a system model links: plant, banks, controller.
  const digihyd::ActuatorPlant plant(cfg.plant, cfg.cylinder_pressure);
  const digihyd::ValveBank supply(cfg.banks.supply_bank);
  const digihyd::ValveBank tank(cfg.banks.tank_bank);
  digihyd::ControllerContext context;
  context.area_a_m2 = cfg.plant.geometry.area_a_m2;
  context.transition_dp_pa = cfg.plant.oil.orifice_transition_pa;
  context.supply_bank = &supply;
  context.tank_bank = &tank;
  const std::unique_ptr<digihyd::Controller> controller =
      digihyd::MakeController(cfg.controller, context);
  Check(controller->Name() == "mbdc", "the default controller is MBDC");
  Check(supply.valve_count() == 3 && tank.valve_count() == 3, "the default banks are 3+3");

  // At rest, asked to hold the closed valve, the controller opens nothing on the supply edge.
  const digihyd::StateVector x0 = plant.EquilibriumState();
  digihyd::Measurements m;
  m.position_m = x0[digihyd::kYa];
  m.p_supply_pa = x0[digihyd::kPrail];
  m.p_a_pa = x0[digihyd::kPa];
  m.p_tank_pa = x0[digihyd::kPtank];
  digihyd::ReferenceSample ref;
  digihyd::ValveCommand cmd;
  controller->Step(m, ref, &cmd);
  Check(cmd.supply_code == 0, "no supply valve opens to hold the closed valve");

  digihyd::RunOptions options;
  options.cycles = 2;
  const digihyd::RunResult run = digihyd::RunClosedLoop(cfg, options);
  const nlohmann::json summary = digihyd::SummaryJson(run, cfg.yaml_text, 2);
  const nlohmann::json& last = summary["last_cycle"];
  const double max_error_mm = 1e3 * last["max_abs_tracking_error_m"].get<double>();
  const double max_lift_mm = 1e3 * last["max_lift_m"].get<double>();
  const double target_lift_mm = 1e3 * last["target_max_lift_m"].get<double>();
  const double balance = last["energy"]["balance_relative"].get<double>();
  Check(summary["cycles"] == 2 && summary["per_cycle"].size() == 2, "two cycles reported");
  Check(summary["controller"] == "mbdc" && summary["banks"] == "3+3", "summary names MBDC 3+3");
  Check(max_error_mm < 2.0, "max tracking error below 2 mm in cycle 2");
  Check(std::abs(max_lift_mm - target_lift_mm) < 1.0, "max lift within 1 mm of the target");
  Check(std::abs(balance) < 0.01, "energy balance within 1 %");
  Check(run.trace.rows() > 0, "a trace was recorded");

  std::printf(
      "consumer: digihyd %s, %s, cycle 2: max |e| %.3f mm, lift %.2f of %.2f mm, "
      "balance %.4f %%, %d failed checks\n",
      digihyd::VersionString().c_str(), config.c_str(), max_error_mm, max_lift_mm, target_lift_mm,
      100.0 * balance, failures);
  return failures == 0 ? 0 : 1;
}
