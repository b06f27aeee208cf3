// independent_rig_log OUT.csv [valves=3] [rate_hz=10000] [duration_s=0.6] [seed=1]
// [curve=lag|linear]
//                     [glitches=0|1] [key=value ...]
// keys: set_pressure_mpa (one supply set pressure for the whole log), bulk_modulus_mpa (the oil
// at another temperature), rig_seed (the valves' rating perturbation; default: seed), so that
// two logs of the same hardware at two operating points can be written.
// Writes a log of the independent rig simulator (independent_rig.h) for trying `digihyd fit` on a
// plant that is not its model. The true values are in the log's metadata lines.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <stdexcept>
#include <string>

#include "independent_rig.h"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr,
                 "usage: independent_rig_log OUT.csv [valves] [rate_hz] [duration_s] [seed] "
                 "[lag|linear] [glitches 0|1] [key=value ...]\n");
    return 2;
  }
  try {
    const int valves = argc > 2 ? std::atoi(argv[2]) : 3;
    independent_rig::RigRun run;
    run.sample_rate_hz = argc > 3 ? std::atof(argv[3]) : 10000.0;
    run.duration_s = argc > 4 ? std::atof(argv[4]) : 0.6;
    run.seed = argc > 5 ? std::strtoull(argv[5], nullptr, 10) : 1;
    std::uint64_t rig_seed = run.seed;
    double set_pressure_pa = 0.0, bulk_modulus_pa = 0.0;
    for (int a = 8; a < argc; ++a) {
      const std::string arg = argv[a];
      const std::size_t eq = arg.find('=');
      if (eq == std::string::npos) throw std::invalid_argument("expected key=value, got " + arg);
      const std::string key = arg.substr(0, eq);
      const double value = std::stod(arg.substr(eq + 1));
      if (key == "set_pressure_mpa") {
        set_pressure_pa = value * 1e6;
      } else if (key == "bulk_modulus_mpa") {
        bulk_modulus_pa = value * 1e6;
      } else if (key == "rig_seed") {
        rig_seed = static_cast<std::uint64_t>(value);
      } else {
        throw std::invalid_argument("unknown key " + key);
      }
    }
    independent_rig::RigParams rig = independent_rig::NominalRig(valves, 0.1, rig_seed);
    if (set_pressure_pa > 0.0) rig.set_pressures_pa = {set_pressure_pa};
    if (bulk_modulus_pa > 0.0) rig.bulk_modulus_pa = bulk_modulus_pa;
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
