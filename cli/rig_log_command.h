#pragma once
// `digihyd rig-log --config FILE --out LOG.csv [--duration 2] [--noise 1] [--glitches]
//                  [--glitch-rate 0.001] [--excitation pulses|tracking|both] [--seed 1]
//                  [--perturb 0.1] [--json]`
//
// Simulates a rig test of the configured plant and valve banks (calibration/
// rig_log_synthesis.h) and writes the log in the rig-log format at 10 kHz: sensor noise
// (--noise scales 1 um position and 20 kPa pressure, 0 = none), 16-bit quantization, optional
// glitches (position dropouts, pressure spikes), valve ratings optionally perturbed from the
// configuration (--perturb: each uniformly within +-fraction, seeded), the true values in the
// log's metadata lines. The file is written whole or not at all.

#include <cstdint>
#include <string>

namespace digihyd {

struct RigLogOptions {
  std::string config_path;
  std::string out_path = "rig-log.csv";
  double duration_s = 2.0;
  double noise_level = 1.0;
  bool glitches = false;
  double glitch_rate = 1e-3;          // per sample (dropouts) and per sample and channel (spikes)
  std::string excitation = "pulses";  // pulses | tracking | both
  std::uint64_t seed = 1;
  double rating_perturbation = 0.0;
  bool json = false;
};

// Returns the exit status (0). Throws InputError (exit 2) for bad input.
int RunRigLog(const RigLogOptions& options);

}  // namespace digihyd
