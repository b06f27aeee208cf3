// libFuzzer target: the strict CSV reader (core/csv.h) behind rig logs and the profile and
// cylinder-pressure table files. Bad input must end in an InputError; anything else is a bug.

#include <cstddef>
#include <cstdint>
#include <string>

#include "core/config.h"
#include "core/csv.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const digihyd::CsvTable t = digihyd::ParseCsv(text, "fuzz.csv");
    for (std::size_t r = 0; r < t.rows.size(); ++r) t.LineOfRow(r);
    for (const std::string& c : t.columns) t.ColumnIndex(c);
  } catch (const digihyd::InputError&) {
  }
  return 0;
}
