#include "cli/fit_command.h"

#include <cstdio>
#include <thread>

#include <fmt/format.h>

#include "calibration/fit_report.h"
#include "calibration/rig_log.h"
#include "calibration/valve_fit.h"
#include "core/config.h"
#include "sim/run_config.h"

namespace digihyd {

int RunFit(const FitCommandOptions& o) {
  if (o.log_paths.empty()) throw InputError("fit: give at least one rig log (--log FILE)");
  FitOptions fo;
  if (o.loss == "huber") {
    fo.loss = FitLoss::kHuber;
  } else if (o.loss == "cauchy") {
    fo.loss = FitLoss::kCauchy;
  } else if (o.loss == "none") {
    fo.loss = FitLoss::kNone;
  } else {
    throw InputError("fit: --loss must be huber, cauchy or none, got '" + o.loss + "'");
  }
  fo.loss_scale = o.loss_scale;
  fo.fit_dead_volume = o.fit_dead_volume;
  fo.fit_transition_pressure = o.fit_transition_pressure;
  fo.fit_sensor_lag = !o.ideal_sensor;
  using Shape = FitOptions::OpeningShape;
  fo.opening_shape = o.opening_shape == "linear"       ? Shape::kLinear
                     : o.opening_shape == "smooth"     ? Shape::kSmooth
                     : o.opening_shape == "configured" ? Shape::kConfigured
                                                       : Shape::kSelect;
  fo.output_error = !o.equation_error_only;
  fo.num_threads = o.threads > 0
                       ? o.threads
                       : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (const std::string& name : o.share) {
    if (name != "bulk_modulus") {
      throw InputError(
          "fit: --share takes bulk_modulus (the valve parameters are always shared), got '" + name +
          "'");
    }
    fo.share_bulk_modulus = true;
  }
  std::string why;
  if (!fo.IsValid(&why)) throw InputError("fit: " + why);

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
