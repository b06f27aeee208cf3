#pragma once
// Conditioning of a rig log for the valve-bank fit (calibration/valve_fit.h), internal to the
// fit:
//
// - usable samples (RigLog::UsableForChamberA), Hampel cleaning of the inputs y, p_S, p_T and
//   of p_A (calibration/signal_conditioning.h; a glitch in a regressor cannot be handled by a
//   loss), the measured output p_A of stage 2 kept raw (its glitches go to the robust loss);
// - stage 1: local-polynomial (Savitzky-Golay) values and slopes of y and p_A, values of p_S
//   and p_T; stage 2: smoothed inputs and window-start pressures;
// - the command edges of every valve, and per time span the valves that act in it (a replay
//   starts where the valve was at rest);
// - the p_A sensor noise floor from the log itself (quiet samples: at rest, every valve closed
//   and settled; else fourth differences).

#include <cstddef>
#include <cstdint>
#include <vector>

#include "calibration/rig_log.h"
#include "calibration/valve_fit.h"
#include "calibration/valve_response_model.h"

namespace digihyd::fit {

inline constexpr double kMadToSigma = 1.4826;

// A log after conditioning.
struct PreparedLog {
  std::vector<double> t;
  std::vector<std::uint8_t> usable;        // UsableForChamberA
  std::vector<std::uint8_t> input_glitch;  // Hampel on y, p_S, p_T
  std::vector<std::uint8_t> pa_glitch;     // Hampel on p_A (a regressor in stage 1)
  // Stage 1: smoothed values and slopes.
  std::vector<double> y1, v1, ps1, pt1, pa1, dpa1;
  // Stage 2: smoothed inputs; measured (raw) p_A; smoothed p_A for window starts.
  std::vector<double> y2, ps2, pt2, pa2, pa_meas;
  std::vector<std::vector<CommandEdge>> edges;  // per valve (supply then tank)
  std::vector<bool> initially_open;
  double noise_floor_pa = 0.0;  // p_A sensor noise (RobustNoiseSigma over quiet samples)
  std::size_t quiet_samples = 0;
};

// One valve's command edges for a replay over a span of samples.
struct ValveTrack {
  int valve = 0;
  const CommandEdge* edges = nullptr;
  std::size_t count = 0;
  bool initially_open = false;
};

// Median of |v| (0 for an empty vector).
double MedianAbs(std::vector<double> v);

// Conditions one log for `model` (bank sizes, longest switching response) with `o`'s smoothing
// and glitch settings.
PreparedLog PrepareLog(const RigLog& log, const FitModel& model, const FitOptions& o);

// The valves that act in [t_begin, t_end] with the edges a replay needs: back to an edge whose
// predecessor lies at least `settle_s` earlier (the valve was then at rest, since every
// response is shorter than max delay + max transition). Valves closed throughout are left out.
std::vector<ValveTrack> TracksFor(const PreparedLog& log, double t_begin, double t_end,
                                  double settle_s);

// Median sample interval of the log (1e-4 s when it has none).
double MedianSampleInterval(const PreparedLog& log);

}  // namespace digihyd::fit
