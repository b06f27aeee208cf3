#include "core/config.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace digihyd {

namespace {

// "FILE:LINE: key 'a.b': what". The key is named unless `what` already quotes it; the location
// is left out when unknown and `what` already names the file.
std::string ComposeConfigMessage(const std::string& file, int line, const std::string& key,
                                 const std::string& what) {
  std::string s;
  if (line > 0) {
    s = fmt::format("{}:{}: ", file, line);
  } else if (!file.empty() && what.find(file) == std::string::npos) {
    s = file + ": ";
  }
  if (!key.empty() && what.find("'" + key + "'") == std::string::npos) {
    s += fmt::format("key '{}': ", key);
  }
  return s + what;
}

// ---------------------------------------------------------------------------------------------
// Units. One table of canonical units; a key suffix names one of them directly
// ("supply_pressure_mpa" -> "mpa"), a unit written in a string is normalized and mapped through
// the alias table ("MPa", "bar", "L/min", "N/(m/s)").

enum class Dimension {
  kPressure,
  kLength,
  kTime,
  kMass,
  kForce,
  kStiffness,
  kDamping,
  kFlow,
  kVolume,
  kArea,
  kFrequency,
  kAngle,
  kVelocity,
  kAcceleration,
  kViscosity,
  kKinematicViscosity,
  kTemperature,
  kDensity,
  kPower,
  kEnergy,
  kFlowPerPressure,
  kInverseLength,
};

std::string_view DimensionName(Dimension d) {
  switch (d) {
    case Dimension::kPressure:
      return "pressure";
    case Dimension::kLength:
      return "length";
    case Dimension::kTime:
      return "time";
    case Dimension::kMass:
      return "mass";
    case Dimension::kForce:
      return "force";
    case Dimension::kStiffness:
      return "stiffness";
    case Dimension::kDamping:
      return "damping";
    case Dimension::kFlow:
      return "flow";
    case Dimension::kVolume:
      return "volume";
    case Dimension::kArea:
      return "area";
    case Dimension::kFrequency:
      return "frequency";
    case Dimension::kAngle:
      return "angle";
    case Dimension::kVelocity:
      return "velocity";
    case Dimension::kAcceleration:
      return "acceleration";
    case Dimension::kViscosity:
      return "dynamic viscosity";
    case Dimension::kKinematicViscosity:
      return "kinematic viscosity";
    case Dimension::kTemperature:
      return "temperature";
    case Dimension::kDensity:
      return "density";
    case Dimension::kPower:
      return "power";
    case Dimension::kEnergy:
      return "energy";
    case Dimension::kFlowPerPressure:
      return "flow-per-pressure";
    case Dimension::kInverseLength:
      return "per-length";
  }
  return "?";
}

struct UnitDef {
  std::string_view suffix;   // as used at the end of a key
  std::string_view display;  // as printed in messages
  Dimension dimension;
  double to_si;              // SI value = value * to_si + offset
  double offset = 0.0;       // only temperatures
  std::string_view example;  // an example string for this dimension
};

constexpr UnitDef kUnits[] = {
    {"pa", "Pa", Dimension::kPressure, 1.0, 0.0, "25 MPa"},
    {"kpa", "kPa", Dimension::kPressure, 1e3, 0.0, "25 MPa"},
    {"mpa", "MPa", Dimension::kPressure, 1e6, 0.0, "25 MPa"},
    {"gpa", "GPa", Dimension::kPressure, 1e9, 0.0, "25 MPa"},
    {"bar", "bar", Dimension::kPressure, 1e5, 0.0, "250 bar"},
    {"mbar", "mbar", Dimension::kPressure, 1e2, 0.0, "250 bar"},
    {"m", "m", Dimension::kLength, 1.0, 0.0, "17 mm"},
    {"cm", "cm", Dimension::kLength, 1e-2, 0.0, "17 mm"},
    {"mm", "mm", Dimension::kLength, 1e-3, 0.0, "17 mm"},
    {"um", "um", Dimension::kLength, 1e-6, 0.0, "17 mm"},
    {"s", "s", Dimension::kTime, 1.0, 0.0, "0.5 ms"},
    {"ms", "ms", Dimension::kTime, 1e-3, 0.0, "0.5 ms"},
    {"us", "us", Dimension::kTime, 1e-6, 0.0, "0.5 ms"},
    {"kg", "kg", Dimension::kMass, 1.0, 0.0, "0.5 kg"},
    {"n", "N", Dimension::kForce, 1.0, 0.0, "2000 N"},
    {"kn", "kN", Dimension::kForce, 1e3, 0.0, "2 kN"},
    {"n_m", "N/m", Dimension::kStiffness, 1.0, 0.0, "60 N/mm"},
    {"n_mm", "N/mm", Dimension::kStiffness, 1e3, 0.0, "60 N/mm"},
    {"n_per_m", "N/m", Dimension::kStiffness, 1.0, 0.0, "60 N/mm"},
    {"n_per_mm", "N/mm", Dimension::kStiffness, 1e3, 0.0, "60 N/mm"},
    {"n_s_m", "N/(m/s)", Dimension::kDamping, 1.0, 0.0, "100 N/(m/s)"},
    {"n_s_per_m", "N/(m/s)", Dimension::kDamping, 1.0, 0.0, "100 N/(m/s)"},
    {"lpm_per_mpa", "L/min/MPa", Dimension::kFlowPerPressure, 1e-3 / 60.0 / 1e6, 0.0,
     "0.01 L/min/MPa"},
    {"per_m", "1/m", Dimension::kInverseLength, 1.0, 0.0, "50 1/m"},
    {"per_mm", "1/mm", Dimension::kInverseLength, 1e3, 0.0, "50 1/m"},
    {"lpm", "L/min", Dimension::kFlow, 1e-3 / 60.0, 0.0, "40 L/min"},
    {"l_min", "L/min", Dimension::kFlow, 1e-3 / 60.0, 0.0, "40 L/min"},
    {"m3_s", "m^3/s", Dimension::kFlow, 1.0, 0.0, "40 L/min"},
    {"m3", "m^3", Dimension::kVolume, 1.0, 0.0, "0.35 L"},
    {"l", "L", Dimension::kVolume, 1e-3, 0.0, "0.35 L"},
    {"cm3", "cm^3", Dimension::kVolume, 1e-6, 0.0, "0.35 L"},
    {"mm3", "mm^3", Dimension::kVolume, 1e-9, 0.0, "0.35 L"},
    {"m2", "m^2", Dimension::kArea, 1.0, 0.0, "707 mm^2"},
    {"cm2", "cm^2", Dimension::kArea, 1e-4, 0.0, "707 mm^2"},
    {"mm2", "mm^2", Dimension::kArea, 1e-6, 0.0, "707 mm^2"},
    {"hz", "Hz", Dimension::kFrequency, 1.0, 0.0, "200 Hz"},
    {"khz", "kHz", Dimension::kFrequency, 1e3, 0.0, "200 Hz"},
    {"rpm", "rpm", Dimension::kFrequency, 1.0 / 60.0, 0.0, "900 rpm"},
    {"deg", "deg", Dimension::kAngle, 3.14159265358979323846 / 180.0, 0.0, "110 deg"},
    {"rad", "rad", Dimension::kAngle, 1.0, 0.0, "110 deg"},
    {"m_s", "m/s", Dimension::kVelocity, 1.0, 0.0, "0.1 m/s"},
    {"mm_s", "mm/s", Dimension::kVelocity, 1e-3, 0.0, "0.1 m/s"},
    {"m_s2", "m/s^2", Dimension::kAcceleration, 1.0, 0.0, "500 m/s^2"},
    {"pa_s", "Pa s", Dimension::kViscosity, 1.0, 0.0, "40 cP"},
    {"cp", "cP", Dimension::kViscosity, 1e-3, 0.0, "40 cP"},
    {"m2_s", "m^2/s", Dimension::kKinematicViscosity, 1.0, 0.0, "46 cSt"},
    {"mm2_s", "mm^2/s", Dimension::kKinematicViscosity, 1e-6, 0.0, "46 cSt"},
    {"cst", "cSt", Dimension::kKinematicViscosity, 1e-6, 0.0, "46 cSt"},
    {"k", "K", Dimension::kTemperature, 1.0, 0.0, "40 C"},
    {"degc", "C", Dimension::kTemperature, 1.0, 273.15, "40 C"},
    {"kg_m3", "kg/m^3", Dimension::kDensity, 1.0, 0.0, "850 kg/m^3"},
    {"w", "W", Dimension::kPower, 1.0, 0.0, "180 kW"},
    {"kw", "kW", Dimension::kPower, 1e3, 0.0, "180 kW"},
    {"j", "J", Dimension::kEnergy, 1.0, 0.0, "5 J"},
    {"kj", "kJ", Dimension::kEnergy, 1e3, 0.0, "5 J"},
};

// Spellings of units in strings, after NormalizeUnit(), that are not a suffix name themselves.
struct UnitAlias {
  std::string_view spelling;
  std::string_view suffix;
};
constexpr UnitAlias kAliases[] = {
    {"micron", "um"},
    {"sec", "s"},
    {"n/m", "n_m"},
    {"n/mm", "n_mm"},
    {"n/(m/s)", "n_s_m"},
    {"ns/m", "n_s_m"},
    {"n/m/s", "n_s_m"},
    {"l/min", "lpm"},
    {"liter/min", "lpm"},
    {"m3/s", "m3_s"},
    {"liter", "l"},
    {"litre", "l"},
    {"ml", "cm3"},
    {"cc", "cm3"},
    {"1/min", "rpm"},
    {"r/min", "rpm"},
    {"rev/min", "rpm"},
    {"degca", "deg"},
    {"degrees", "deg"},
    {"m/s", "m_s"},
    {"mm/s", "mm_s"},
    {"m/s2", "m_s2"},
    {"pas", "pa_s"},
    {"mpas", "cp"},
    {"m2/s", "m2_s"},
    {"mm2/s", "mm2_s"},
    {"c", "degc"},
    {"kg/m3", "kg_m3"},
    {"l/min/mpa", "lpm_per_mpa"},
    {"lpm/mpa", "lpm_per_mpa"},
    {"1/m", "per_m"},
    {"1/mm", "per_mm"},
};

const UnitDef* FindUnitBySuffix(std::string_view suffix) {
  for (const UnitDef& u : kUnits) {
    if (u.suffix == suffix) return &u;
  }
  return nullptr;
}

// Lower-case ASCII, drop blanks and multiplication dots, spell superscripts and micro/degree
// signs in ASCII: "N·s/m" -> "ns/m", "m³" -> "m3", "µm" -> "um", "°C" -> "degc".
std::string NormalizeUnit(std::string_view unit) {
  std::string s;
  for (std::size_t i = 0; i < unit.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(unit[i]);
    auto next_is = [&](std::string_view utf8) { return unit.substr(i, utf8.size()) == utf8; };
    if (c == ' ' || c == '\t' || c == '*' || c == '^' || c == '.') continue;
    if (next_is("\xC2\xB7") || next_is("\xE2\x8B\x85")) {  // middle dot, dot operator
      i += next_is("\xC2\xB7") ? 1 : 2;
      continue;
    }
    if (next_is("\xC2\xB2")) {
      s += '2';
      ++i;
      continue;
    }  // superscript 2
    if (next_is("\xC2\xB3")) {
      s += '3';
      ++i;
      continue;
    }  // superscript 3
    if (next_is("\xC2\xB5") || next_is("\xCE\xBC")) {
      s += 'u';
      ++i;
      continue;
    }  // micro
    if (next_is("\xC2\xB0")) {
      s += "deg";
      ++i;
      continue;
    }  // degree sign
    s += static_cast<char>(std::tolower(c));
  }
  return s;
}

const UnitDef* FindUnitBySpelling(std::string_view spelled) {
  const std::string n = NormalizeUnit(spelled);
  if (const UnitDef* u = FindUnitBySuffix(n)) {
    // Suffix names with '_' are not spellings ("n_m" is written "N/m").
    if (n.find('_') == std::string::npos) return u;
  }
  for (const UnitAlias& a : kAliases) {
    if (a.spelling == n) return FindUnitBySuffix(a.suffix);
  }
  return nullptr;
}

// Parses a whole string as a finite double ("+1.5e3" included). No partial matches.
bool ParseDouble(std::string_view s, double* out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  return ec == std::errc() && ptr == s.data() + s.size();
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

std::string FormatNumber(double v) { return fmt::format("{:.9g}", v); }

std::string DescribeRange(const Range& r) {
  const bool has_min = std::isfinite(r.min);
  const bool has_max = std::isfinite(r.max);
  if (has_min && has_max) {
    return fmt::format(" in {}{}, {}]", r.min_exclusive ? "(" : "[", FormatNumber(r.min),
                       FormatNumber(r.max));
  }
  if (has_min) return fmt::format(" {} {}", r.min_exclusive ? ">" : ">=", FormatNumber(r.min));
  if (has_max) return fmt::format(" <= {}", FormatNumber(r.max));
  return "";
}

bool InRange(const Range& r, double v) {
  if (r.min_exclusive ? !(v > r.min) : !(v >= r.min)) return false;
  return v <= r.max;
}

// ---------------------------------------------------------------------------------------------
// The document: a copy of the YAML tree with lines and read flags.

struct Value;
struct Entry;

struct Value {
  enum class Kind { kNull, kScalar, kSequence, kMap };
  Kind kind = Kind::kNull;
  std::string scalar;
  int line = 0;
  std::vector<Value> sequence;
  std::vector<Entry> map;
  mutable std::vector<std::string> queried;  // keys asked for by loaders (for "expected one of")
};

struct Entry {
  std::string key;
  int line = 0;
  Value value;
  mutable bool read = false;
};

struct Document {
  std::string file;
  Value root;
};

int LineOf(const YAML::Node& n) { return n.Mark().line >= 0 ? n.Mark().line + 1 : 0; }

Value Convert(const YAML::Node& node, const std::string& file, const std::string& path) {
  Value v;
  v.line = LineOf(node);
  switch (node.Type()) {
    case YAML::NodeType::Undefined:
    case YAML::NodeType::Null:
      v.kind = Value::Kind::kNull;
      break;
    case YAML::NodeType::Scalar:
      v.kind = Value::Kind::kScalar;
      v.scalar = node.Scalar();
      break;
    case YAML::NodeType::Sequence: {
      v.kind = Value::Kind::kSequence;
      int i = 0;
      for (const YAML::Node& item : node) {
        v.sequence.push_back(Convert(item, file, fmt::format("{}[{}]", path, i++)));
      }
      break;
    }
    case YAML::NodeType::Map:
      v.kind = Value::Kind::kMap;
      for (const auto& kv : node) {
        const int line = LineOf(kv.first);
        if (!kv.first.IsScalar()) {
          throw ConfigError(
              file, line, path,
              fmt::format("in '{}': a key must be a plain name", path.empty() ? "<root>" : path));
        }
        Entry e;
        e.key = kv.first.Scalar();
        e.line = line;
        const std::string child_path = path.empty() ? e.key : path + "." + e.key;
        for (const Entry& other : v.map) {
          if (other.key == e.key) {
            throw ConfigError(
                file, line, child_path,
                fmt::format("duplicate key '{}' (first given on line {})", child_path, other.line));
          }
        }
        e.value = Convert(kv.second, file, child_path);
        // A null value has no position of its own (yaml-cpp marks the next token).
        if (e.value.line == 0 || e.value.kind == Value::Kind::kNull) e.value.line = line;
        v.map.push_back(std::move(e));
      }
      break;
  }
  return v;
}

// Messages stay on one line and short: escape line breaks, cut long block scalars.
std::string OneLine(std::string_view text) {
  std::string shown;
  for (char c : text) {
    if (c == '\n') {
      shown += "\\n";
    } else if (c == '\r' || c == '\t') {
      shown += ' ';
    } else {
      shown += c;
    }
  }
  if (shown.size() > 80) shown = shown.substr(0, 77) + "...";
  return shown;
}

std::string DescribeValue(const Value& v) {
  switch (v.kind) {
    case Value::Kind::kNull:
      return "nothing (empty value)";
    case Value::Kind::kScalar:
      return fmt::format("'{}'", OneLine(v.scalar));
    case Value::Kind::kSequence:
      return "a list";
    case Value::Kind::kMap:
      return "a mapping";
  }
  return "?";
}

}  // namespace

// ---------------------------------------------------------------------------------------------

ConfigError::ConfigError(std::string file, int line, std::string key, const std::string& what)
    : InputError(ComposeConfigMessage(file, line, key, what)),
      file_(std::move(file)),
      line_(line),
      key_(std::move(key)) {}

struct ConfigNode::Impl {
  std::shared_ptr<const Document> doc;
  const Value* map = nullptr;  // nullptr: an absent section (empty mapping)
  std::string path;
  int line = 0;

  std::string FullKey(std::string_view key) const {
    if (path.empty()) return std::string(key);
    if (key.empty()) return path;
    return path + "." + std::string(key);
  }

  [[noreturn]] void Throw(int at_line, std::string_view key, const std::string& text) const {
    const std::string full = FullKey(key);
    const std::string what =
        key.empty() ? fmt::format("section '{}': {}", full.empty() ? "<root>" : full, text)
                    : fmt::format("key '{}': {}", full, text);
    throw ConfigError(doc->file, at_line, full, what);
  }

  void NoteQueried(std::string_view key) const {
    if (map == nullptr) return;
    if (std::find(map->queried.begin(), map->queried.end(), key) == map->queried.end()) {
      map->queried.emplace_back(key);
    }
  }

  const Entry* Find(std::string_view key) const {
    if (map == nullptr) return nullptr;
    for (const Entry& e : map->map) {
      if (e.key == key) return &e;
    }
    return nullptr;
  }

  // Marks the key as read; nullptr if absent.
  const Entry* Read(std::string_view key) const {
    NoteQueried(key);
    const Entry* e = Find(key);
    if (e != nullptr) e->read = true;
    return e;
  }

  std::string ExpectedNumber(std::string_view key, const Range& range) const {
    const std::string_view suffix = UnitSuffixOfKey(key);
    const UnitDef* unit = FindUnitBySuffix(suffix);
    if (unit == nullptr) return "a plain number" + DescribeRange(range);
    return fmt::format("a number{} in {} (or a string with a {} unit, e.g. \"{}\")",
                       DescribeRange(range), unit->display, DimensionName(unit->dimension),
                       unit->example);
  }

  // Parses a scalar as a number in the key's unit; `what_key` names the key in errors.
  double ParseNumber(const Value& v, std::string_view key, const Range& range) const {
    const std::string expected = ExpectedNumber(key, range);
    if (v.kind != Value::Kind::kScalar) {
      Throw(v.line, key, fmt::format("expected {}, got {}", expected, DescribeValue(v)));
    }
    const std::string_view text = Trim(v.scalar);
    double value = 0.0;
    std::string converted_note;
    if (!ParseDouble(text, &value)) {
      // "<number> <unit>": the longest numeric prefix, then the unit.
      std::string_view num = text;
      if (!num.empty() && num.front() == '+') num.remove_prefix(1);
      const auto [ptr, ec] = std::from_chars(num.data(), num.data() + num.size(), value);
      const std::string_view unit_text =
          ec == std::errc() ? Trim(std::string_view(ptr, num.data() + num.size() - ptr))
                            : std::string_view();
      if (ec != std::errc() || unit_text.empty()) {
        Throw(v.line, key, fmt::format("expected {}, got {}", expected, DescribeValue(v)));
      }
      const std::string_view suffix = UnitSuffixOfKey(key);
      const UnitDef* to = FindUnitBySuffix(suffix);
      if (to == nullptr) {
        Throw(
            v.line, key,
            fmt::format("expected a plain number (the key has no unit), got {}", DescribeValue(v)));
      }
      const UnitDef* from = FindUnitBySpelling(unit_text);
      if (from == nullptr) {
        Throw(v.line, key,
              fmt::format("expected {}, got {} (unknown unit '{}')", expected, DescribeValue(v),
                          OneLine(unit_text)));
      }
      if (from->dimension != to->dimension) {
        Throw(v.line, key,
              fmt::format("expected {}, got {} (a {}, not a {})", expected, DescribeValue(v),
                          DimensionName(from->dimension), DimensionName(to->dimension)));
      }
      value = ((value * from->to_si + from->offset) - to->offset) / to->to_si;
      converted_note = fmt::format(" (= {} {})", FormatNumber(value), to->display);
    }
    if (!std::isfinite(value)) {
      Throw(v.line, key, fmt::format("expected a finite number, got {}", DescribeValue(v)));
    }
    if (!InRange(range, value)) {
      Throw(v.line, key,
            fmt::format("expected {}, got {}{}", expected, DescribeValue(v), converted_note));
    }
    return value;
  }
};

ConfigNode::ConfigNode(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}
ConfigNode::~ConfigNode() = default;
ConfigNode::ConfigNode(const ConfigNode&) = default;
ConfigNode& ConfigNode::operator=(const ConfigNode&) = default;

namespace {
std::shared_ptr<Document> ParseDocument(const std::string& text, const std::string& name) {
  auto doc = std::make_shared<Document>();
  doc->file = name;
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    const int line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
    throw ConfigError(name, line, "", fmt::format("malformed YAML: {}", e.msg));
  } catch (const YAML::Exception& e) {
    const int line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
    throw ConfigError(name, line, "", fmt::format("malformed YAML: {}", e.msg));
  }
  if (root.IsNull() || !root.IsDefined()) {
    doc->root.kind = Value::Kind::kMap;  // an empty file: every default
    doc->root.line = 1;
    return doc;
  }
  if (!root.IsMap()) {
    const int line = LineOf(root);
    throw ConfigError(name, line, "",
                      "expected a mapping of sections (plant:, supply:, ...) at the top "
                      "level");
  }
  doc->root = Convert(root, name, "");
  doc->root.line = 1;
  return doc;
}
}  // namespace

ConfigNode ConfigNode::LoadFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    throw ConfigError(path, 0, "", fmt::format("cannot read config file '{}' (a directory)", path));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, 0, "", fmt::format("cannot read config file '{}'", path));
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path, 0, "", fmt::format("cannot read config file '{}'", path));
  return FromString(ss.str(), path);
}

ConfigNode ConfigNode::FromString(const std::string& yaml_text, const std::string& name) {
  std::shared_ptr<Document> doc = ParseDocument(yaml_text, name);
  auto impl = std::make_shared<Impl>();
  impl->map = &doc->root;
  impl->line = doc->root.line;
  impl->doc = std::move(doc);
  return ConfigNode(std::move(impl));
}

bool ConfigNode::Has(std::string_view key) const {
  impl_->NoteQueried(key);
  return impl_->Find(key) != nullptr;
}

std::string ConfigNode::Path() const { return impl_->path; }
const std::string& ConfigNode::File() const { return impl_->doc->file; }
int ConfigNode::Line() const { return impl_->line; }

ConfigNode ConfigNode::Section(std::string_view key) const {
  std::optional<ConfigNode> s = OptionalSection(key);
  if (s) return *s;
  auto impl = std::make_shared<Impl>();
  impl->doc = impl_->doc;
  impl->map = nullptr;
  impl->path = impl_->FullKey(key);
  impl->line = impl_->line;
  return ConfigNode(std::move(impl));
}

std::optional<ConfigNode> ConfigNode::OptionalSection(std::string_view key) const {
  const Entry* e = impl_->Read(key);
  if (e == nullptr) return std::nullopt;
  auto impl = std::make_shared<Impl>();
  impl->doc = impl_->doc;
  impl->path = impl_->FullKey(key);
  impl->line = e->line;
  if (e->value.kind == Value::Kind::kNull) {
    impl->map = nullptr;  // `engine:` with nothing under it: all defaults
  } else if (e->value.kind == Value::Kind::kMap) {
    impl->map = &e->value;
  } else {
    impl_->Throw(
        e->line, key,
        fmt::format("expected a section (a mapping of keys), got {}", DescribeValue(e->value)));
  }
  return ConfigNode(std::move(impl));
}

std::vector<ConfigNode> ConfigNode::SectionList(std::string_view key) const {
  std::vector<ConfigNode> out;
  const Entry* e = impl_->Read(key);
  if (e == nullptr || e->value.kind == Value::Kind::kNull) return out;
  if (e->value.kind != Value::Kind::kSequence) {
    impl_->Throw(e->line, key,
                 fmt::format("expected a list of sections, got {}", DescribeValue(e->value)));
  }
  for (std::size_t i = 0; i < e->value.sequence.size(); ++i) {
    const Value& item = e->value.sequence[i];
    const std::string item_key = fmt::format("{}[{}]", key, i);
    if (item.kind != Value::Kind::kMap) {
      impl_->Throw(
          item.line, item_key,
          fmt::format("expected a section (a mapping of keys), got {}", DescribeValue(item)));
    }
    auto impl = std::make_shared<Impl>();
    impl->doc = impl_->doc;
    impl->map = &item;
    impl->path = impl_->FullKey(item_key);
    impl->line = item.line;
    out.push_back(ConfigNode(std::move(impl)));
  }
  return out;
}

double ConfigNode::Number(std::string_view key, double default_value, Range range) const {
  const std::optional<double> v = OptionalNumber(key, range);
  return v ? *v : default_value;
}

double ConfigNode::RequiredNumber(std::string_view key, Range range) const {
  const std::optional<double> v = OptionalNumber(key, range);
  if (!v) {
    impl_->Throw(
        impl_->line, "",
        fmt::format("missing required key '{}' ({})", key, impl_->ExpectedNumber(key, range)));
  }
  return *v;
}

std::optional<double> ConfigNode::OptionalNumber(std::string_view key, Range range) const {
  const Entry* e = impl_->Read(key);
  if (e == nullptr) return std::nullopt;
  return impl_->ParseNumber(e->value, key, range);
}

int ConfigNode::Integer(std::string_view key, int default_value, int min, int max) const {
  const Entry* e = impl_->Read(key);
  if (e == nullptr) return default_value;
  const std::string expected = fmt::format("an integer in [{}, {}]", min, max);
  const Value& v = e->value;
  double d = 0.0;
  if (v.kind != Value::Kind::kScalar || !ParseDouble(Trim(v.scalar), &d) || d != std::floor(d) ||
      d < min || d > max) {
    impl_->Throw(v.line, key, fmt::format("expected {}, got {}", expected, DescribeValue(v)));
  }
  return static_cast<int>(d);
}

bool ConfigNode::Boolean(std::string_view key, bool default_value) const {
  const Entry* e = impl_->Read(key);
  if (e == nullptr) return default_value;
  const Value& v = e->value;
  if (v.kind == Value::Kind::kScalar) {
    std::string s(Trim(v.scalar));
    std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
    if (s == "true" || s == "yes" || s == "on") return true;
    if (s == "false" || s == "no" || s == "off") return false;
  }
  impl_->Throw(v.line, key, fmt::format("expected true or false, got {}", DescribeValue(v)));
}

std::string ConfigNode::String(std::string_view key, const std::string& default_value) const {
  const Entry* e = impl_->Read(key);
  if (e == nullptr) return default_value;
  if (e->value.kind != Value::Kind::kScalar) {
    impl_->Throw(e->value.line, key,
                 fmt::format("expected a string, got {}", DescribeValue(e->value)));
  }
  return e->value.scalar;
}

std::string ConfigNode::Choice(std::string_view key, const std::string& default_value,
                               std::initializer_list<std::string_view> allowed) const {
  const Entry* e = impl_->Read(key);
  if (e == nullptr) return default_value;
  std::string list;
  for (std::string_view a : allowed) {
    if (!list.empty()) list += ", ";
    list += a;
  }
  if (e->value.kind == Value::Kind::kScalar) {
    for (std::string_view a : allowed) {
      if (a == e->value.scalar) return e->value.scalar;
    }
  }
  impl_->Throw(e->value.line, key,
               fmt::format("expected one of: {}; got {}", list, DescribeValue(e->value)));
}

std::vector<double> ConfigNode::NumberList(std::string_view key,
                                           const std::vector<double>& default_value, Range range,
                                           std::size_t length) const {
  const Entry* e = impl_->Read(key);
  if (e == nullptr) return default_value;
  const Value& v = e->value;
  const std::string what_len =
      length == 0 ? std::string("a non-empty list") : fmt::format("a list of {}", length);
  if (v.kind != Value::Kind::kSequence || v.sequence.empty() ||
      (length != 0 && v.sequence.size() != length)) {
    const std::string got = v.kind == Value::Kind::kSequence
                                ? fmt::format("a list of {}", v.sequence.size())
                                : DescribeValue(v);
    impl_->Throw(
        v.line, key,
        fmt::format("expected {} ({}), got {}", what_len, impl_->ExpectedNumber(key, range), got));
  }
  std::vector<double> out;
  out.reserve(v.sequence.size());
  for (std::size_t i = 0; i < v.sequence.size(); ++i) {
    try {
      out.push_back(impl_->ParseNumber(v.sequence[i], key, range));
    } catch (const ConfigError& err) {
      // Name the entry: "key 'profile.lift_mm' entry 3: ...".
      const std::string full = impl_->FullKey(key);
      std::string msg = err.what();
      const std::string tag = fmt::format("key '{}': ", full);
      const std::size_t pos = msg.find(tag);
      if (pos != std::string::npos) msg = msg.substr(pos + tag.size());
      impl_->Throw(err.line(), key, fmt::format("entry {}: {}", i + 1, msg));
    }
  }
  return out;
}

std::vector<std::vector<double>> ConfigNode::NumberTable(
    std::string_view key, const std::vector<std::vector<double>>& default_value,
    std::size_t columns) const {
  const Entry* e = impl_->Read(key);
  if (e == nullptr) return default_value;
  const Value& v = e->value;
  const std::string expected = fmt::format("a non-empty list of rows of {} numbers", columns);
  if (v.kind != Value::Kind::kSequence || v.sequence.empty()) {
    impl_->Throw(v.line, key, fmt::format("expected {}, got {}", expected, DescribeValue(v)));
  }
  std::vector<std::vector<double>> out;
  for (std::size_t r = 0; r < v.sequence.size(); ++r) {
    const Value& row = v.sequence[r];
    if (row.kind != Value::Kind::kSequence || row.sequence.size() != columns) {
      const std::string got = row.kind == Value::Kind::kSequence
                                  ? fmt::format("a row of {}", row.sequence.size())
                                  : DescribeValue(row);
      impl_->Throw(row.line, key,
                   fmt::format("row {}: expected {} numbers, got {}", r + 1, columns, got));
    }
    std::vector<double> values;
    for (std::size_t c = 0; c < columns; ++c) {
      const Value& cell = row.sequence[c];
      double d = 0.0;
      if (cell.kind != Value::Kind::kScalar || !ParseDouble(Trim(cell.scalar), &d) ||
          !std::isfinite(d)) {
        impl_->Throw(cell.line, key,
                     fmt::format("row {} column {}: expected a plain number, got {}", r + 1, c + 1,
                                 DescribeValue(cell)));
      }
      values.push_back(d);
    }
    out.push_back(std::move(values));
  }
  return out;
}

void ConfigNode::Fail(std::string_view key, const std::string& expected) const {
  if (key.empty()) impl_->Throw(impl_->line, "", "expected " + expected);
  const Entry* e = impl_->Find(key);
  if (e == nullptr) impl_->Throw(impl_->line, key, "expected " + expected);
  const std::string got =
      e->value.kind == Value::Kind::kScalar ? ", got " + DescribeValue(e->value) : "";
  impl_->Throw(e->line, key, "expected " + expected + got);
}

namespace {
// Depth-first in document order, so the first unknown key by line is reported.
void FinishMap(const Document& doc, const Value& map, const std::string& path) {
  for (const Entry& e : map.map) {
    const std::string full = path.empty() ? e.key : path + "." + e.key;
    if (!e.read) {
      std::string expected;
      for (const std::string& k : map.queried) {
        if (!expected.empty()) expected += ", ";
        expected += k;
      }
      const std::string what =
          expected.empty() ? fmt::format("unknown key '{}' (this section takes no keys here)", full)
                           : fmt::format("unknown key '{}' (expected one of: {})", full, expected);
      throw ConfigError(doc.file, e.line, full, what);
    }
    if (e.value.kind == Value::Kind::kMap) {
      FinishMap(doc, e.value, full);
    } else if (e.value.kind == Value::Kind::kSequence) {
      for (std::size_t i = 0; i < e.value.sequence.size(); ++i) {
        if (e.value.sequence[i].kind == Value::Kind::kMap) {
          FinishMap(doc, e.value.sequence[i], fmt::format("{}[{}]", full, i));
        }
      }
    }
  }
}
}  // namespace

void ConfigNode::Finish() const {
  if (impl_->map == nullptr) return;
  FinishMap(*impl_->doc, *impl_->map, impl_->path);
}

// ---------------------------------------------------------------------------------------------

std::string_view UnitSuffixOfKey(std::string_view key) {
  if (key == "rpm") return key;  // the one unit that is a whole key
  // Longest tail of '_'-separated tokens that names a unit, with at least one token before it.
  for (int tokens = 4; tokens >= 1; --tokens) {
    std::size_t pos = key.size();
    bool ok = true;
    for (int t = 0; t < tokens; ++t) {
      if (pos == 0) {
        ok = false;
        break;
      }
      const std::size_t us = key.rfind('_', pos - 1);
      if (us == std::string_view::npos) {
        ok = false;
        break;
      }
      pos = us;
    }
    if (!ok || pos == 0) continue;
    const std::string_view tail = key.substr(pos + 1);
    if (FindUnitBySuffix(tail) != nullptr) return tail;
  }
  return {};
}

double ConvertUnit(double value, std::string_view from_unit, std::string_view to_suffix) {
  const UnitDef* to = FindUnitBySuffix(to_suffix);
  if (to == nullptr) {
    throw std::invalid_argument(fmt::format("unknown unit suffix '{}'", to_suffix));
  }
  const UnitDef* from = FindUnitBySpelling(from_unit);
  if (from == nullptr) throw std::invalid_argument(fmt::format("unknown unit '{}'", from_unit));
  if (from->dimension != to->dimension) {
    throw std::invalid_argument(fmt::format("unit '{}' is a {}, not a {} ({})", from_unit,
                                            DimensionName(from->dimension),
                                            DimensionName(to->dimension), to->display));
  }
  return ((value * from->to_si + from->offset) - to->offset) / to->to_si;
}

}  // namespace digihyd
