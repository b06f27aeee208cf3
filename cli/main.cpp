// digihyd: simulate, linearize, fit, synthesize rig logs, evaluate operating envelopes, size valve
// banks and benchmark the controller step for the digital-hydraulic EHVA.
//
// Exit status: 0 success, 2 bad input (one message on stderr, no output folder left behind),
// 3 a simulation that diverged (message names time, crank angle and state), 130 a study
// interrupted by Ctrl-C (resumable with --resume).

#include <cstdint>
#include <cstdio>
#include <exception>
#include <string>

#include <CLI/CLI.hpp>

#include "cli/bench_command.h"
#include "cli/compare_command.h"
#include "cli/completion.h"
#include "cli/diagnose_command.h"
#include "cli/envelope_command.h"
#include "cli/fit_command.h"
#include "cli/linearize_command.h"
#include "cli/rig_log_command.h"
#include "cli/simulate_command.h"
#include "cli/size_command.h"
#include "cli/sweep_command.h"
#include "cli/tune_command.h"
#include "core/config.h"
#include "core/data_dir.h"
#include "core/version.h"
#include "sim/closed_loop.h"

namespace {

// The command line as typed, quoted for a POSIX shell where needed (for resume hints).
std::string CommandLine(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    const bool plain = !a.empty() && a.find_first_not_of(
                                         "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLM"
                                         "NOPQRSTUVWXYZ0123456789_-+=./,:@%") == std::string::npos;
    std::string quoted = "'";
    for (char c : a) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
    s += (i ? " " : "") + (plain ? a : quoted + "'");
  }
  return s;
}

int Fail(const std::string& msg, int status) {
  std::fprintf(stderr, "digihyd: %s\n", msg.c_str());
  return status;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"digihyd: digital-hydraulic valve actuator simulator and controller", "digihyd"};
  app.require_subcommand(1);
  app.set_version_flag("--version", digihyd::VersionString());

  digihyd::SimulateOptions sim;
  sim.config_path = digihyd::ShippedConfigPath("w20-exhaust-3p3.yaml");
  auto* simulate = app.add_subcommand("simulate", "Closed-loop simulation of engine cycles");
  simulate->add_option("--config", sim.config_path, "YAML run configuration")
      ->capture_default_str();
  simulate->add_option("--cycles", sim.cycles, "Number of engine cycles (default: from config)")
      ->check(CLI::Range(1, 100000));
  simulate->add_option("--out", sim.out_dir, "Output folder")->capture_default_str();
  simulate->add_flag("--json", sim.json, "Print summary.json to stdout");
  simulate
      ->add_option("--noise", sim.noise,
                   "Variability preset (noise.level): none or default (sensor noise, "
                   "cylinder-pressure and supply variation)")
      ->check(CLI::IsMember({"none", "default"}));
  simulate->add_option("--seed", sim.seed, "Seed of the noise (noise.seed)")
      ->check(CLI::Range(0L, 2147483647L));

  digihyd::LinearizeOptions lin;
  lin.config_path = digihyd::ShippedConfigPath("thesis-linear.yaml");
  auto* linearize = app.add_subcommand("linearize", "Linear analysis of the thesis-linear model");
  linearize->add_option("--config", lin.config_path, "YAML configuration")->capture_default_str();
  linearize->add_flag("--json", lin.json, "Print one JSON object");
  linearize->add_option("--out", lin.out_dir, "Folder for Bode plots (PNG)");

  digihyd::FitCommandOptions fit;
  fit.config_path = digihyd::ShippedConfigPath("w20-exhaust-3p3.yaml");
  auto* fit_cmd =
      app.add_subcommand("fit", "Fit valve ratings, switching times and bulk modulus to rig logs");
  fit_cmd->add_option("--config", fit.config_path, "YAML configuration (geometry, bank layout)")
      ->capture_default_str();
  fit_cmd->add_option("--log", fit.log_paths, "Rig log CSV (repeat for several)")->required();
  fit_cmd->add_flag("--json", fit.json, "Print one JSON object");
  fit_cmd->add_option("--out", fit.out_dir, "Folder for fit.json, valves_fit.yaml and plots");
  fit_cmd->add_option("--loss", fit.choices.loss, "Robust loss")
      ->check(CLI::IsMember({"huber", "cauchy", "none"}))
      ->capture_default_str();
  fit_cmd->add_option("--loss-scale", fit.choices.loss_scale, "Robust threshold in residual scales")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  fit_cmd->add_flag("--fit-dead-volume", fit.choices.fit_dead_volume, "Also estimate V_A0");
  fit_cmd->add_flag("--fit-transition-pressure", fit.choices.fit_transition_pressure,
                    "Also estimate the laminar transition dp_t");
  fit_cmd
      ->add_option("--opening-shape", fit.choices.opening_shape,
                   "Valve opening between delay and full stroke: select (try linear and "
                   "smooth, keep the better), linear, smooth or configured")
      ->check(CLI::IsMember({"select", "linear", "smooth", "configured"}))
      ->capture_default_str();
  fit_cmd->add_flag("--ideal-sensor", fit.choices.ideal_sensor,
                    "Hold the p_A sensor lag at 0 instead of fitting it");
  fit_cmd->add_flag("--equation-error-only", fit.choices.equation_error_only,
                    "Skip the output-error refinement");
  fit_cmd->add_option("--threads", fit.choices.threads, "Solver threads (0: every core)")
      ->check(CLI::NonNegativeNumber);
  fit_cmd->add_option("--share", fit.choices.share,
                      "Share between the logs (bulk_modulus; default: one B per log)");
  digihyd::DiagnoseCommandOptions diagnose;
  diagnose.config_path = digihyd::ShippedConfigPath("w20-exhaust-3p3.yaml");
  auto* diagnose_cmd = app.add_subcommand(
      "diagnose", "Valve health (healthy/degraded/stuck) from a log of normal operation");
  diagnose_cmd->add_option("--config", diagnose.config_path, "YAML configuration (nominal banks)");
  diagnose_cmd->add_option("--log", diagnose.log_path, "Log CSV (rig-log format)")->required();
  diagnose_cmd->add_flag("--json", diagnose.json, "Print one JSON object");
  diagnose_cmd->add_option("--out", diagnose.out_dir, "Folder for diagnosis.json and .txt");
  diagnose_cmd->add_option("--rating-threshold", diagnose.rating_threshold,
                           "Relative rating change that counts as degraded");
  diagnose_cmd->add_option("--threads", diagnose.threads, "Solver threads (0: every core)");

  digihyd::RigLogOptions rig;
  rig.config_path = digihyd::ShippedConfigPath("w20-exhaust-3p3.yaml");
  auto* rig_cmd = app.add_subcommand("rig-log", "Synthesize a rig log from a simulated rig test");
  rig_cmd->add_option("--config", rig.config_path, "YAML configuration")->capture_default_str();
  rig_cmd->add_option("--out", rig.out_path, "Log file to write")->required();
  rig_cmd->add_option("--duration", rig.duration_s, "Duration [s]")
      ->check(CLI::Range(0.01, 600.0))
      ->capture_default_str();
  rig_cmd->add_option("--noise", rig.noise_level, "Sensor noise scale (0: none)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  rig_cmd->add_flag("--glitches", rig.glitches, "Add position dropouts and pressure spikes");
  rig_cmd->add_option("--glitch-rate", rig.glitch_rate, "Glitches per sample")
      ->check(CLI::Range(0.0, 0.1))
      ->capture_default_str();
  rig_cmd->add_option("--excitation", rig.excitation, "Valve excitation")
      ->check(CLI::IsMember({"pulses", "tracking", "both"}))
      ->capture_default_str();
  rig_cmd->add_option("--seed", rig.seed, "Random seed")->capture_default_str();
  rig_cmd
      ->add_option("--perturb", rig.rating_perturbation,
                   "Perturb each rating uniformly within +-fraction (truth in metadata)")
      ->check(CLI::Range(0.0, 0.5))
      ->capture_default_str();
  rig_cmd->add_flag("--json", rig.json, "Print the truth as JSON");

  digihyd::EnvelopeOptions env;
  auto* envelope = app.add_subcommand(
      "envelope", "Run a configuration over an operating grid and judge every settled cycle");
  envelope->add_option("--config", env.config_path, "YAML run configuration")->required();
  envelope
      ->add_option(
          "--grid", env.grid,
          "Operating points: default (81), small (4), between (159) or a CSV file with columns "
          "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa")
      ->capture_default_str();
  envelope->add_option("--cycles", env.cycles, "Engine cycles per point")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  envelope->add_option("--settled", env.settled_cycles, "Judge the last K cycles of each point")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  envelope->add_option("--set", env.overrides, "KEY=VALUE override at every point (repeatable)");
  envelope->add_option("--jobs", env.jobs, "Worker threads (0: every core)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  envelope->add_flag("--resume", env.resume, "Continue an interrupted run from DIR.partial/");
  envelope->add_flag_function(
      "--no-progress", [&](std::int64_t) { env.progress = false; }, "No progress line on stderr");
  envelope->add_option("--out", env.out_dir, "Output folder")->required();
  env.command_line = CommandLine(argc, argv);
  digihyd::SweepOptions swp;
  auto* sweep = app.add_subcommand(
      "sweep", "Vary configuration keys one at a time or in full factorial, metrics per run");
  sweep->add_option("--config", swp.config_path, "YAML run configuration")->required();
  sweep->add_option("--vary", swp.vary, "KEY=v1,v2,... (dotted configuration key, repeatable)")
      ->required();
  sweep->add_option("--set", swp.overrides, "KEY=VALUE override of every run (repeatable)");
  sweep->add_flag("--full-factorial", swp.full_factorial,
                  "Every combination of the values (default: one key at a time)");
  sweep->add_option("--cycles", swp.cycles, "Engine cycles per run")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  sweep->add_option("--settled", swp.settled_cycles, "Metrics are means of the last K cycles")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  sweep->add_option("--jobs", swp.jobs, "Worker threads (0: every core)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  sweep->add_flag("--resume", swp.resume, "Continue an interrupted run from DIR.partial/");
  sweep->add_option("--plot", swp.plot, "Metrics to plot against the varied keys, comma separated");
  sweep->add_flag_function(
      "--no-progress", [&](std::int64_t) { swp.progress = false; }, "No progress line on stderr");
  sweep->add_option("--out", swp.out_dir, "Output folder")->required();
  swp.command_line = CommandLine(argc, argv);
  digihyd::SizeOptions size;
  auto* size_cmd = app.add_subcommand(
      "size", "Size the nP+nT valve banks over an operating grid and valve faults");
  size_cmd->add_option("--config", size.config_path, "YAML run configuration (banks, MBDC)")
      ->required();
  size_cmd->add_option("--bank", size.bank, "Bank shape nP+nT")->capture_default_str();
  size_cmd->add_option("--coding", size.coding, "binary, fibonacci, equal or free ratings")
      ->check(CLI::IsMember({"binary", "fibonacci", "equal", "free"}))
      ->capture_default_str();
  size_cmd->add_option("--catalogue", size.catalogue,
                       "File of available ratings, L/min one per line (default: R20 1-40)");
  size_cmd->add_option("--evaluate", size.evaluate,
                       "Judge one bank without search: \"P=2.5,5,10;T=4.5,9,18\"");
  size_cmd
      ->add_option("--grid", size.grid,
                   "Operating points: default (81), small (4), between (159) or a CSV")
      ->capture_default_str();
  size_cmd->add_option("--faults", size.faults, "none, stuck-closed or all (also stuck open)")
      ->check(CLI::IsMember({"none", "stuck-closed", "all"}))
      ->capture_default_str();
  size_cmd->add_option("--search", size.search, "optimizer (NLopt Subplex) or exhaustive")
      ->check(CLI::IsMember({"optimizer", "exhaustive"}))
      ->capture_default_str();
  size_cmd->add_option("--budget", size.budget, "Most candidates evaluated")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  size_cmd->add_option("--cycles", size.cycles, "Engine cycles per candidate-point")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  size_cmd->add_option("--settled", size.settled_cycles, "Judge the last K cycles")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  size_cmd->add_option("--gains", size.gains, "rule (from the bank) or config (the file's)")
      ->check(CLI::IsMember({"rule", "config"}))
      ->capture_default_str();
  size_cmd->add_option("--jobs", size.jobs, "Worker threads (0: every core)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  size_cmd->add_flag("--resume", size.resume, "Continue an interrupted study from DIR.partial/");
  size_cmd->add_flag_function(
      "--no-progress", [&](std::int64_t) { size.progress = false; }, "No progress on stderr");
  size_cmd->add_option("--out", size.out_dir, "Output folder")->required();
  size.command_line = CommandLine(argc, argv);
  digihyd::CompareOptions cmp;
  auto* compare = app.add_subcommand(
      "compare", "Run P, state, ILC, MBC and MBDC controllers over operating points, side by side");
  compare->add_option("--config", cmp.config_path,
                      "YAML list of controllers (default: the seven shipped rows)");
  compare
      ->add_option("--points", cmp.points,
                   "Operating points: default (3), small (1) or a CSV file with columns "
                   "lift_mm,rpm,dp_evo_mpa,supply_pressure_mpa")
      ->capture_default_str();
  compare->add_option("--cycles", cmp.cycles, "Engine cycles per run")
      ->check(CLI::Range(2, 100000))
      ->capture_default_str();
  compare->add_option("--jobs", cmp.jobs, "Worker threads (0: every core)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  compare->add_flag("--resume", cmp.resume, "Continue an interrupted run from DIR.partial/");
  compare->add_flag_function(
      "--no-progress", [&](std::int64_t) { cmp.progress = false; }, "No progress line on stderr");
  compare->add_option("--out", cmp.out_dir, "Output folder")->required();
  cmp.command_line = CommandLine(argc, argv);
  digihyd::TuneCommandOptions tune;
  auto* tune_cmd = app.add_subcommand(
      "tune", "Fill the MBC/MBDC gain table over an operating grid by closed-loop search");
  tune_cmd->add_option("--config", tune.config_path, "YAML run configuration")->required();
  tune_cmd
      ->add_option("--grid", tune.grid,
                   "Operating points: default (81), small (4), between (159) or a CSV file")
      ->capture_default_str();
  tune_cmd->add_option("--budget", tune.budget, "Closed-loop evaluations per table node")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  tune_cmd->add_option("--cycles", tune.cycles, "Engine cycles per run (default 16; 20 evaluating)")
      ->check(CLI::Range(1, 100000));
  tune_cmd->add_option("--settled", tune.settled_cycles, "Judge the last K cycles (8; 10)")
      ->check(CLI::Range(1, 100000));
  tune_cmd->add_option("--set", tune.overrides, "KEY=VALUE override at every point (repeatable)");
  tune_cmd->add_option("--jobs", tune.jobs, "Worker threads (0: every core)")
      ->check(CLI::Range(0, 4096))
      ->capture_default_str();
  tune_cmd->add_flag("--resume", tune.resume, "Continue an interrupted run from DIR.partial/");
  tune_cmd->add_flag("--between", tune.between,
                     "Also judge each node at the midpoints to its neighbouring nodes");
  tune_cmd->add_flag("--evaluate", tune.evaluate,
                     "No tuning: run the configuration over the grid, write the envelope table");
  tune_cmd->add_flag_function(
      "--no-progress", [&](std::int64_t) { tune.progress = false; }, "No progress line on stderr");
  tune_cmd->add_option("--out", tune.out_dir, "Output folder")->required();
  tune.command_line = CommandLine(argc, argv);
  digihyd::BenchOptions bench;
  bench.config_path = digihyd::ShippedConfigPath("w20-exhaust-3p3.yaml");
  auto* bench_cmd = app.add_subcommand(
      "bench", "Controller step time on the inputs of a recorded closed-loop run");
  bench_cmd->add_option("--config", bench.config_path, "YAML run configuration")
      ->capture_default_str();
  bench_cmd->add_option("--banks", bench.banks, "Bank sizes N+M, comma separated (MBDC)")
      ->default_str("2+2,3+3,4+4,5+5,6+6");
  bench_cmd->add_option("--search", bench.search, "all or one MBDC search mode")
      ->capture_default_str();
  bench_cmd->add_option("--cycles", bench.cycles, "Closed-loop cycles recorded (default: config)")
      ->check(CLI::Range(1, 10000));
  bench_cmd->add_option("--repeat", bench.repeat, "Timed replays per row")
      ->check(CLI::Range(2, 100))
      ->capture_default_str();
  bench_cmd->add_flag("--json", bench.json, "Print one JSON object");
  bench_cmd->add_option("--out", bench.out_dir, "Folder for bench.csv, bench.json, bench.png");

  std::string shell = "bash";
  auto* completion = app.add_subcommand("completion", "Print a shell completion script");
  completion->add_option("shell", shell, "Shell")->check(CLI::IsMember({"bash"}));

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    return Fail(std::string(e.what()) + " (see digihyd --help)", 2);
  }

  try {
    if (*simulate) return digihyd::RunSimulate(sim);
    if (*linearize) return digihyd::RunLinearize(lin);
    if (*fit_cmd) return digihyd::RunFit(fit);
    if (*diagnose_cmd) return digihyd::RunDiagnose(diagnose);
    if (*rig_cmd) return digihyd::RunRigLog(rig);
    if (*envelope) return digihyd::RunEnvelope(env);
    if (*sweep) return digihyd::RunSweep(swp);
    if (*size_cmd) return digihyd::RunSize(size);
    if (*compare) return digihyd::RunCompare(cmp);
    if (*tune_cmd) return digihyd::RunTune(tune);
    if (*bench_cmd) return digihyd::RunBench(bench);
    if (*completion) {
      std::fputs(digihyd::BashCompletion(app).c_str(), stdout);
      return 0;
    }
  } catch (const digihyd::InputError& e) {
    return Fail(e.what(), 2);
  } catch (const digihyd::SimulationDiverged& e) {
    return Fail(e.what(), 3);
  } catch (const std::exception& e) {
    return Fail(std::string("internal error: ") + e.what(), 1);
  }
  return 0;
}
