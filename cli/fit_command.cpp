#include "cli/fit_command.h"

#include <cstdio>

#include <fmt/format.h>

#include "calibration/fit_report.h"
#include "calibration/rig_log.h"
#include "calibration/valve_fit.h"
#include "core/config.h"
#include "sim/run_config.h"

namespace digihyd {

int RunFit(const FitCommandOptions& o) {
  if (o.log_paths.empty()) throw InputError("fit: give at least one rig log (--log FILE)");
  const FitOptions fo = FitOptionsFromChoices(o.choices, ChoiceSpelling::kFlags);

  const RunConfig config = LoadRunConfig(o.config_path);
  if (config.plant.valve_kind != ValveKind::kBanks) {
    throw InputError(o.config_path + ": fit needs a valve-bank configuration (valves.kind: banks)");
  }
  const FitModel model = FitModelFromConfig(config.plant, config.banks);
  const RigLogLayout layout = RigLogLayoutOf(model);
  std::vector<RigLog> logs;
  for (const std::string& path : o.log_paths) {
    logs.push_back(ReadRigLog(path, layout));
    for (const std::string& c : logs.back().unknown_columns) {
      std::fprintf(stderr, "digihyd fit: %s: unknown column '%s' ignored\n", path.c_str(),
                   c.c_str());
    }
  }

  const FitSummary summary = FitValveBanks(model, logs, fo);
  FitOutputFiles files;
  if (!o.out_dir.empty()) files = WriteFitOutputs(o.out_dir, summary, model);

  if (o.json) {
    std::puts(FitSummaryJson(summary).c_str());
  } else {
    fmt::print("digihyd fit: {} ({}+{} banks), {} log(s), {} samples, {} loss, {:.2f} s\n",
               config.source, model.supply_valves.size(), model.tank_valves.size(), logs.size(),
               summary.samples_total, FitLossName(fo.loss), summary.solve_time_s);
    std::fputs(FitSummaryTable(summary).c_str(), stdout);
    if (!o.out_dir.empty()) {
      fmt::print("outputs in {}:", o.out_dir);
      for (const std::string& f : files.files) fmt::print(" {}", f);
      fmt::print("\n");
    }
  }
  if (!o.out_dir.empty() && !files.plot_written) {
    std::fprintf(stderr, "digihyd fit: %s\n", files.plot_message.c_str());
  }
  return 0;
}

}  // namespace digihyd
