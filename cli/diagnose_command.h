#pragma once
// `digihyd diagnose --config FILE --log LOG.csv [--json] [--out DIR] [--rating-threshold 0.2]
//                   [--threads N]`
//
// Valve-bank health check from a log of normal operation (calibration/valve_diagnosis.h): each
// on/off valve healthy, degraded, stuck closed or stuck open, with the evidence (fitted rating
// against nominal with its uncertainty, switching instants where the pressure did not answer).
// --out writes diagnosis.json and diagnosis.txt (all or nothing). Exit status 0 (also when a
// fault is found: the verdict is in the report), 2 for bad input with nothing written.

#include <string>

namespace digihyd {

struct DiagnoseCommandOptions {
  std::string config_path;
  std::string log_path;
  bool json = false;
  std::string out_dir;
  double rating_threshold = 0.2;
  int threads = 0;
};

int RunDiagnose(const DiagnoseCommandOptions& options);

}  // namespace digihyd
