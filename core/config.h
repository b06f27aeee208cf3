#pragma once
// Strict YAML configuration (ehva-model.md §10).
//
// - Unknown keys are errors: every section is closed with Finish(), which names the first key
//   that nobody read, with file and line, and the keys that were expected.
// - A value carries its unit in the key name (`supply_pressure_mpa`) and is returned in that
//   unit; a string value with a unit ("250 bar", "25 MPa") is converted to the key's unit.
// - Wrong type, unit or range: ConfigError naming file, line, key and what was expected, on one
//   line: "run.yaml:12: key 'supply.supply_pressure_mpa': expected a number > 0 in MPa (or a
//   string with a pressure unit, e.g. "25 MPa"), got '17 mm' (a length, not a pressure)".
// - Unit suffixes of keys (longest '_'-separated tail, at least one name token before it; the
//   bare key "rpm" too): pa kpa mpa gpa bar mbar | m cm mm um | s ms us | kg | n kn |
//   n_m n_per_m n_mm n_per_mm (stiffness) | n_s_m n_s_per_m (damping) | lpm l_min m3_s |
//   m3 l cm3 mm3 | m2 cm2 mm2 | hz khz rpm | deg rad | m_s mm_s | m_s2 | pa_s cp |
//   m2_s mm2_s cst | k degc | kg_m3 | w kw | j kj | lpm_per_mpa | per_m per_mm.
//   Any other key is dimensionless and takes plain numbers only.
//   Units in strings: "250 bar", "25 MPa", "40 L/min", "17 mm", "0.5 ms", "60 N/mm",
//   "100 N/(m/s)", "40 cP", "0.35 L", "900 rpm", "40 C", "1 µm", "m³", ... (case-insensitive).
// - Duplicate keys are errors (YAML would silently keep one).

#include <initializer_list>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace digihyd {

// Every bad-input error of the program derives from InputError: the CLI prints what() once
// and exits with status 2.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class ConfigError : public InputError {
 public:
  // what() = "FILE:LINE: key 'KEY': WHAT". The location is left out when line is 0 and `what`
  // already names the file; "key 'KEY': " is left out when `what` already quotes the key.
  ConfigError(std::string file, int line, std::string key, const std::string& what);
  const std::string& file() const { return file_; }
  int line() const { return line_; }  // 1-based; 0 when unknown
  const std::string& key() const { return key_; }

 private:
  std::string file_;
  int line_;
  std::string key_;
};

// Closed interval for a numeric value, in the key's unit.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_exclusive = false;  // e.g. ratings must be > 0
  static Range Positive() { return {0.0, std::numeric_limits<double>::infinity(), true}; }
  static Range NonNegative() { return {0.0, std::numeric_limits<double>::infinity(), false}; }
  static Range Fraction() { return {0.0, 1.0, false}; }
};

// A YAML mapping with strict key bookkeeping. Cheap to copy (shared state); a child section
// shares the "read keys" record with the tree, so Finish() on the root checks every level.
class ConfigNode {
 public:
  // Throws ConfigError for a missing/unreadable file or malformed YAML (with its line).
  static ConfigNode LoadFile(const std::string& path);
  static ConfigNode FromString(const std::string& yaml_text, const std::string& name = "<string>");

  ~ConfigNode();
  ConfigNode(const ConfigNode&);
  ConfigNode& operator=(const ConfigNode&);

  bool Has(std::string_view key) const;
  // Dotted path of this section from the root, e.g. "valves.supply_bank".
  std::string Path() const;
  const std::string& File() const;
  int Line() const;

  // A nested mapping. An absent optional section yields an empty mapping (all defaults).
  ConfigNode Section(std::string_view key) const;
  std::optional<ConfigNode> OptionalSection(std::string_view key) const;
  // A list of mappings, e.g. `valves: [{rating_lpm: 2.5}, ...]`.
  std::vector<ConfigNode> SectionList(std::string_view key) const;

  double Number(std::string_view key, double default_value, Range range = {}) const;
  double RequiredNumber(std::string_view key, Range range = {}) const;
  std::optional<double> OptionalNumber(std::string_view key, Range range = {}) const;
  int Integer(std::string_view key, int default_value, int min, int max) const;
  bool Boolean(std::string_view key, bool default_value) const;
  std::string String(std::string_view key, const std::string& default_value) const;
  // One of `allowed`; the error lists them.
  std::string Choice(std::string_view key, const std::string& default_value,
                     std::initializer_list<std::string_view> allowed) const;
  // A list of numbers in the key's unit; `length` = 0 means any non-empty length.
  std::vector<double> NumberList(std::string_view key, const std::vector<double>& default_value,
                                 Range range = {}, std::size_t length = 0) const;
  // Rows of plain numbers (no unit strings: the columns differ in unit), e.g. a table
  // [[lift, rpm, kp, ...], ...], each of `columns` entries.
  std::vector<std::vector<double>> NumberTable(
      std::string_view key, const std::vector<std::vector<double>>& default_value,
      std::size_t columns) const;

  // Error for this section's key (or the section itself with key ""), with its line:
  // "FILE:LINE: key 'a.b': expected <expected>, got '<value>'" (the value when it is a scalar).
  [[noreturn]] void Fail(std::string_view key, const std::string& expected) const;

  // Throws ConfigError for the first key (in document order) in this section or below that was
  // never read: "FILE:LINE: unknown key 'plant.actuator_mas_kg' (expected one of: <the keys the
  // loaders asked for in that section>)". Has() counts as asking, not as reading.
  void Finish() const;

 private:
  struct Impl;
  explicit ConfigNode(std::shared_ptr<Impl> impl);
  std::shared_ptr<Impl> impl_;
};

// Unit of a key from its suffix: "supply_pressure_mpa" -> "mpa". Empty when dimensionless.
std::string_view UnitSuffixOfKey(std::string_view key);
// Converts `value` given in `from_unit` (as written in a string, e.g. "bar", "MPa", "L/min",
// "mm") into the unit named by the key suffix `to_suffix`. Throws std::invalid_argument when
// the units are unknown or of different dimensions.
double ConvertUnit(double value, std::string_view from_unit, std::string_view to_suffix);

}  // namespace digihyd
