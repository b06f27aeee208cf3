// libFuzzer target: the rig-log reader (rig-log-format.md) for valve-bank rigs of 1..4 + 1..4
// valves and proportional rigs; the first byte picks the layout, the rest is the file.
// Bad input must end in an InputError; anything else is a bug.

#include <cstddef>
#include <cstdint>
#include <string>

#include "calibration/rig_log.h"
#include "core/config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  digihyd::RigLogLayout layout;
  layout.supply_valves = 1 + (data[0] & 3);
  layout.tank_valves = 1 + ((data[0] >> 2) & 3);
  layout.proportional = (data[0] & 16) != 0;
  const std::string text(reinterpret_cast<const char*>(data + 1), size - 1);
  try {
    const digihyd::RigLog log = digihyd::ParseRigLog(text, "fuzz.csv", layout);
    for (std::size_t k = 0; k < log.size(); ++k) log.UsableForChamberA(k);
  } catch (const digihyd::InputError&) {
  }
  return 0;
}
