#pragma once
// Overrides of a YAML run configuration by dotted key: `engine.rpm=400`,
// `supply.supply_pressure_mpa="28 MPa"`, `controller.mbdc.kp_open_per_s=300`,
// `valves.supply_bank.valves[1].rating_lpm=4` (a list entry by 0-based index).
//
// ApplyConfigOverrides returns new YAML text with each value set (missing sections are created),
// for the strict loader to read (sim/run_config.h: ParseRunConfig). It knows nothing of the
// schema: whether a key exists, and whether its value is valid, is judged by the loader, whose
// errors sim/run_config.h maps back onto the override. What it rejects itself is a malformed
// override: no '=', an empty or malformed key path, a value that is not YAML, a path through a
// plain value or past the end of a list, and the same key given twice.
//
// Comments and layout of the base text are not kept (the text is re-emitted).

#include <string>
#include <string_view>
#include <vector>

#include "core/config.h"

namespace digihyd {

struct ConfigOverride {
  std::string key;    // dotted path, e.g. "engine.rpm" or "controller.mbc.table[0]"
  std::string value;  // YAML text of the value: "400", "25 MPa", "[0.017, 900, 650]"
  // As the user wrote it (the key alone when there is no value).
  std::string Text() const { return value.empty() ? key : key + "=" + value; }
};

// A malformed override, or one the loader rejected. what() names the override:
// "override 'engine.rpm.x=1': 'engine.rpm' holds a value, not a section".
class ConfigOverrideError : public InputError {
 public:
  ConfigOverrideError(const ConfigOverride& override_entry, const std::string& what);
  const std::string& override_text() const { return text_; }

 private:
  std::string text_;
};

// "KEY=VALUE" (the first '=' splits; whitespace around key and value is trimmed).
// Throws ConfigOverrideError for a missing '=', an empty key or value, or a malformed key path.
ConfigOverride ParseConfigOverride(std::string_view text);

// The base text with every override applied in order. `name` names the base in errors about
// its own YAML (ConfigError). Throws ConfigOverrideError as described above.
std::string ApplyConfigOverrides(const std::string& yaml_text,
                                 const std::vector<ConfigOverride>& overrides,
                                 const std::string& name = "<config>");

// True when the configuration key `key` (as a loader error names it, e.g.
// "valves.supply_bank.valves[1].rating_lpm") lies at, below or above the override's key, so
// that an error about it is an error about that override.
bool OverrideConcernsKey(const ConfigOverride& override_entry, std::string_view key);

}  // namespace digihyd
