// digihyd: simulate, linearize, fit and synthesize rig logs for the digital-hydraulic EHVA.
//
// Exit status: 0 success, 2 bad input (one message on stderr, no output folder left behind),
// 3 a simulation that diverged (message names time, crank angle and state).

#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "cli/linearize_command.h"
#include "cli/simulate_command.h"
#include "core/config.h"
#include "sim/closed_loop.h"

#ifndef DIGIHYD_CONFIG_DIR
#define DIGIHYD_CONFIG_DIR "configs"
#endif

namespace {

std::string ConfigPath(const char* name) { return std::string(DIGIHYD_CONFIG_DIR) + "/" + name; }

int Fail(const std::string& msg, int status) {
  std::fprintf(stderr, "digihyd: %s\n", msg.c_str());
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"digihyd: digital-hydraulic valve actuator simulator and controller", "digihyd"};
  app.require_subcommand(1);

  digihyd::SimulateOptions sim;
  sim.config_path = ConfigPath("w20-exhaust-p.yaml");
  auto* simulate = app.add_subcommand("simulate", "Closed-loop simulation of engine cycles");
  simulate->add_option("--config", sim.config_path, "YAML run configuration")
      ->capture_default_str();
  simulate->add_option("--cycles", sim.cycles, "Number of engine cycles (default: from config)")
      ->check(CLI::Range(1, 100000));
  simulate->add_option("--out", sim.out_dir, "Output folder")->capture_default_str();
  simulate->add_flag("--json", sim.json, "Print summary.json to stdout");

  digihyd::LinearizeOptions lin;
  lin.config_path = ConfigPath("thesis-linear.yaml");
  auto* linearize = app.add_subcommand("linearize", "Linear analysis of the thesis-linear model");
  linearize->add_option("--config", lin.config_path, "YAML configuration")->capture_default_str();
  linearize->add_flag("--json", lin.json, "Print one JSON object");
  linearize->add_option("--out", lin.out_dir, "Folder for Bode plots (PNG)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return Fail(std::string(e.what()) + " (see digihyd --help)", 2);
  }

  try {
    if (*simulate) return digihyd::RunSimulate(sim);
    if (*linearize) return digihyd::RunLinearize(lin);
  } catch (const digihyd::InputError& e) {
    return Fail(e.what(), 2);
  } catch (const digihyd::SimulationDiverged& e) {
    return Fail(e.what(), 3);
  } catch (const std::exception& e) {
    return Fail(std::string("internal error: ") + e.what(), 1);
  }
  return 0;
}
