// independent_rig_log OUT.csv [valves=3] [rate_hz=10000] [duration_s=0.6] [seed=1]
// [curve=lag|linear]
//                     [glitches=0|1]
// Writes a log of the independent rig simulator (independent_rig.h) for trying `digihyd fit` on a
// plant that is not its model. The true values are in the log's metadata lines.
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "independent_rig.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: independent_rig_log OUT.csv [valves] [rate_hz] [duration_s] [seed] "
                 "[lag|linear] [glitches 0|1]\n");
    return 2;
  }
  try {
    const int valves = argc > 2 ? std::atoi(argv[2]) : 3;
    independent_rig::RigRun run;
    run.sample_rate_hz = argc > 3 ? std::atof(argv[3]) : 10000.0;
    run.duration_s = argc > 4 ? std::atof(argv[4]) : 0.6;
    run.seed = argc > 5 ? std::strtoull(argv[5], nullptr, 10) : 1;
    independent_rig::RigParams rig = independent_rig::NominalRig(valves, 0.1, run.seed);
    if (argc > 6 && std::string(argv[6]) == "linear") {
      rig.curve = independent_rig::OpeningCurve::kLinearRamp;
    }
    if (argc > 7 && std::atoi(argv[7]) != 0) {
      run.sensors.position_dropout_rate = 1e-3;
      run.sensors.pressure_spike_rate = 1e-3;
    }
    independent_rig::WriteCsv(argv[1], independent_rig::Simulate(rig, run));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "independent_rig_log: %s\n", e.what());
    return 2;
  }
  return 0;
}
