#include "cli/diagnose_command.h"

#include <cstdio>
#include <fstream>
#include <thread>

#include <fmt/format.h>

#include "calibration/rig_log.h"
#include "calibration/valve_diagnosis.h"
#include "calibration/valve_fit.h"
#include "core/config.h"
#include "core/staging_dir.h"
#include "sim/run_config.h"

namespace digihyd {

int RunDiagnose(const DiagnoseCommandOptions& o) {
  if (o.log_path.empty()) throw InputError("diagnose: give a log (--log FILE)");
  DiagnosisOptions d;
  d.rating_threshold = o.rating_threshold;
  d.fit.num_threads = o.threads > 0
                          ? o.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::string why;
  if (!d.IsValid(&why)) throw InputError("diagnose: " + why);
  const RunConfig config = LoadRunConfig(o.config_path);
  if (config.plant.valve_kind != ValveKind::kBanks) {
    throw InputError(o.config_path +
                     ": diagnose needs a valve-bank configuration (valves.kind: banks)");
  }
  const FitModel model = FitModelFromConfig(config.plant, config.banks);
  const RigLog log = ReadRigLog(o.log_path, RigLogLayoutOf(model));
  for (const std::string& c : log.unknown_columns) {
    std::fprintf(stderr, "digihyd diagnose: %s: unknown column '%s' ignored\n", o.log_path.c_str(),
                 c.c_str());
  }
  const DiagnosisReport report = DiagnoseValves(model, log, d);
  const std::string table = DiagnosisTable(report);
  const std::string json = DiagnosisJson(report);
  if (!o.out_dir.empty()) {
    StagingDir staging(o.out_dir);
    for (const auto& [name, text] :
         {std::pair{"diagnosis.json", json + "\n"}, std::pair{"diagnosis.txt", table}}) {
      std::ofstream f(staging.File(name));
      f << text;
      if (!f) throw InputError(o.out_dir + ": cannot write " + name);
    }
    staging.Commit();
  }
  if (o.json) {
    std::puts(json.c_str());
  } else {
    fmt::print("digihyd diagnose: {} ({}+{} banks), {} samples\n", o.log_path,
               model.supply_valves.size(), model.tank_valves.size(), log.size());
    std::fputs(table.c_str(), stdout);
  }
  return 0;
}

}  // namespace digihyd
