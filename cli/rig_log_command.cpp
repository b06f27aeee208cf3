#include "cli/rig_log_command.h"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "calibration/rig_log.h"
#include "calibration/rig_log_synthesis.h"
#include "core/config.h"
#include "core/named_choice.h"
#include "core/units.h"
#include "sim/run_config.h"

namespace digihyd {

int RunRigLog(const RigLogOptions& o) {
  RigLogSynthesisOptions so;
  so.excitation = NamedChoice<RigExcitation>("rig-log: --excitation", o.excitation,
                                             {{"pulses", RigExcitation::kPulses},
                                              {"tracking", RigExcitation::kTracking},
                                              {"both", RigExcitation::kBoth}});
  if (!(o.noise_level >= 0.0) || o.noise_level > 100.0) {
    throw InputError("rig-log: --noise must be in [0, 100] (1 = 1 um, 20 kPa)");
  }
  so.duration_s = o.duration_s;
  so.add_noise = o.noise_level > 0.0;
  so.noise.position_sigma_m *= o.noise_level;
  so.noise.pressure_sigma_pa *= o.noise_level;
  if (o.glitches) {
    so.glitches.position_dropout_rate = o.glitch_rate;
    so.glitches.pressure_spike_rate = o.glitch_rate;
  }
  so.seed = o.seed;
  so.rating_perturbation = o.rating_perturbation;
  std::string why;
  if (!so.IsValid(&why)) throw InputError("rig-log: " + why);

  const RunConfig config = LoadRunConfig(o.config_path);
  if (config.plant.valve_kind != ValveKind::kBanks) {
    throw InputError(o.config_path + ": rig-log simulates a valve-bank rig (valves.kind: banks)");
  }
  so.rig_name = "digihyd rig-log from " + config.source;
  const SynthesizedRigLog s = SynthesizeRigLog(config.plant, config.banks, so);

  // Whole or nothing: a temporary file next to the target, renamed into place.
  namespace fs = std::filesystem;
  const fs::path target(o.out_path);
  const fs::path temp = fs::path(o.out_path + ".partial-" + std::to_string(::getpid()));
  try {
    WriteRigLog(temp.string(), s.log);
  } catch (...) {
    std::error_code ec;
    fs::remove(temp, ec);
    throw;
  }
  std::error_code ec;
  fs::rename(temp, target, ec);
  if (ec) {
    fs::remove(temp, ec);
    throw InputError(o.out_path + ": cannot write the rig log");
  }

  if (o.json) {
    nlohmann::json j;
    j["log"] = o.out_path;
    j["samples"] = s.log.size();
    j["duration_s"] = s.log.time_s.back();
    j["excitation"] = RigExcitationName(so.excitation);
    j["true_bulk_modulus_pa"] = s.true_bulk_modulus_pa;
    nlohmann::json valves = nlohmann::json::array();
    for (int e = 0; e < 2; ++e) {
      const ValveBankParams& bank = e == 0 ? s.true_banks.supply_bank : s.true_banks.tank_bank;
      for (std::size_t i = 0; i < bank.valves.size(); ++i) {
        valves.push_back({{"edge", e == 0 ? "P" : "T"},
                          {"index", i + 1},
                          {"rating_lpm", units::ToLpm(bank.valves[i].rating_m3s)},
                          {"rating_dp_mpa", units::ToMPa(bank.valves[i].rating_dp_pa)}});
      }
    }
    j["true_valves"] = valves;
    j["position_dropouts"] = s.position_dropouts;
    j["pressure_spikes"] = s.pressure_spikes;
    std::puts(j.dump(2).c_str());
  } else {
    fmt::print("digihyd rig-log: {} -> {}: {} samples ({:.3f} s at {:.0f} Hz), {} excitation\n",
               config.source, o.out_path, s.log.size(), s.log.time_s.back(), so.sample_rate_hz,
               RigExcitationName(so.excitation));
    fmt::print("true ratings [L/min]: P");
    for (const auto& v : s.true_banks.supply_bank.valves)
      fmt::print(" {:.4g}", units::ToLpm(v.rating_m3s));
    fmt::print(", T");
    for (const auto& v : s.true_banks.tank_bank.valves)
      fmt::print(" {:.4g}", units::ToLpm(v.rating_m3s));
    fmt::print("; bulk modulus {:.1f} MPa\n", units::ToMPa(s.true_bulk_modulus_pa));
    fmt::print("noise x{:g}, glitches: {} position dropouts, {} pressure spikes\n", o.noise_level,
               s.position_dropouts, s.pressure_spikes);
  }
  return 0;
}

}  // namespace digihyd
