#include "core/config_overrides.h"

#include <cctype>
#include <optional>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

namespace digihyd {

namespace {

// One step of a key path: a mapping key, or a list index.
struct PathStep {
  std::string name;  // empty for an index step
  std::optional<std::size_t> index;
  std::string shown;  // the path up to and including this step, for messages
};

std::string_view Trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

bool IsNameChar(char c) {
  return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
}

// "a.b[1].c" -> a, b, [1], c. Throws ConfigOverrideError naming the override.
std::vector<PathStep> SplitKeyPath(const ConfigOverride& o) {
  const std::string& k = o.key;
  auto fail = [&](const std::string& what) -> std::vector<PathStep> {
    throw ConfigOverrideError(
        o, fmt::format("malformed key '{}': {} (expected section.key, e.g. engine.rpm, or "
                       "list[index].key)",
                       k, what));
  };
  std::vector<PathStep> steps;
  std::string shown;
  std::size_t i = 0;
  if (k.empty()) return fail("it is empty");
  while (i < k.size()) {
    const std::size_t start = i;
    while (i < k.size() && IsNameChar(k[i])) ++i;
    if (i == start) return fail(fmt::format("a name is missing at character {}", start + 1));
    PathStep step;
    step.name = k.substr(start, i - start);
    shown += (shown.empty() ? "" : ".") + step.name;
    step.shown = shown;
    steps.push_back(step);
    while (i < k.size() && k[i] == '[') {
      const std::size_t close = k.find(']', i);
      if (close == std::string::npos) return fail("'[' without ']'");
      const std::string digits = k.substr(i + 1, close - i - 1);
      if (digits.empty() || digits.size() > 6 ||
          digits.find_first_not_of("0123456789") != std::string::npos) {
        return fail(fmt::format("'[{}]' is not a list index (0, 1, ...)", digits));
      }
      PathStep index_step;
      index_step.index = std::stoul(digits);
      shown += "[" + digits + "]";
      index_step.shown = shown;
      steps.push_back(index_step);
      i = close + 1;
    }
    if (i == k.size()) break;
    if (k[i] != '.') return fail(fmt::format("unexpected '{}' at character {}", k[i], i + 1));
    ++i;
    if (i == k.size()) return fail("it ends with '.'");
  }
  return steps;
}

YAML::Node ParseValue(const ConfigOverride& o) {
  try {
    YAML::Node v = YAML::Load(o.value);
    if (!v.IsDefined() || v.IsNull()) {
      throw ConfigOverrideError(o, "the value is empty (write KEY=VALUE)");
    }
    return v;
  } catch (const YAML::Exception& e) {
    throw ConfigOverrideError(o, fmt::format("value '{}' is not valid YAML ({})", o.value, e.msg));
  }
}

std::string KindOf(const YAML::Node& n) {
  if (n.IsScalar()) return fmt::format("a value ('{}')", n.Scalar());
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a section";
  return "nothing";
}

void Apply(YAML::Node& root, const ConfigOverride& o) {
  const std::vector<PathStep> steps = SplitKeyPath(o);
  const YAML::Node value = ParseValue(o);
  // `node` walks down by reset(), never by assignment: assigning a yaml-cpp Node writes into
  // the tree.
  YAML::Node node;
  node.reset(root);
  for (std::size_t s = 0; s < steps.size(); ++s) {
    const PathStep& step = steps[s];
    const bool last = s + 1 == steps.size();
    const std::string parent =
        s == 0 ? std::string("the top level") : "'" + steps[s - 1].shown + "'";
    YAML::Node child;
    if (step.index) {
      if (!node.IsSequence()) {
        throw ConfigOverrideError(o, fmt::format("{} is {}, not a list, so it has no entry [{}]",
                                                 parent, KindOf(node), *step.index));
      }
      if (*step.index >= node.size()) {
        throw ConfigOverrideError(o, fmt::format("{} has {} entries, so [{}] does not exist",
                                                 parent, node.size(), *step.index));
      }
      child.reset(node[*step.index]);
      if (last) {
        node[*step.index] = value;
        return;
      }
    } else {
      if (!node.IsMap()) {
        throw ConfigOverrideError(o,
                                  fmt::format("{} holds {}, not a section", parent, KindOf(node)));
      }
      if (last) {
        node[step.name] = value;
        return;
      }
      child.reset(node[step.name]);
      if (!child.IsDefined() || child.IsNull()) {
        node[step.name] = YAML::Node(YAML::NodeType::Map);  // a missing or empty section
        child.reset(node[step.name]);
      }
    }
    node.reset(child);
  }
}

}  // namespace

ConfigOverrideError::ConfigOverrideError(const ConfigOverride& override_entry,
                                         const std::string& what)
    : InputError(fmt::format("override '{}': {}", override_entry.Text(), what)),
      text_(override_entry.Text()) {}

ConfigOverride ParseConfigOverride(std::string_view text) {
  const std::size_t eq = text.find('=');
  ConfigOverride o;
  if (eq == std::string_view::npos) {
    o.key = std::string(Trim(text));
    throw ConfigOverrideError(o, "expected KEY=VALUE, e.g. engine.rpm=400");
  }
  o.key = std::string(Trim(text.substr(0, eq)));
  o.value = std::string(Trim(text.substr(eq + 1)));
  SplitKeyPath(o);
  if (o.value.empty()) throw ConfigOverrideError(o, "the value is empty (write KEY=VALUE)");
  return o;
}

std::string ApplyConfigOverrides(const std::string& yaml_text,
                                 const std::vector<ConfigOverride>& overrides,
                                 const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    const int line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
    throw ConfigError(name, line, "", fmt::format("malformed YAML: {}", e.msg));
  }
  if (!root.IsDefined() || root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) {
    throw ConfigError(name, 0, "", "expected a mapping of sections (plant:, supply:, ...)");
  }
  for (std::size_t i = 0; i < overrides.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      if (overrides[j].key == overrides[i].key) {
        throw ConfigOverrideError(overrides[i], fmt::format("key '{}' is already set by '{}'",
                                                            overrides[i].key, overrides[j].Text()));
      }
    }
    Apply(root, overrides[i]);
  }
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

bool OverrideConcernsKey(const ConfigOverride& override_entry, std::string_view key) {
  const std::string_view a = override_entry.key;
  const std::string_view shorter = a.size() <= key.size() ? a : key;
  const std::string_view longer = a.size() <= key.size() ? key : a;
  if (shorter.empty() || longer.substr(0, shorter.size()) != shorter) return false;
  if (longer.size() == shorter.size()) return true;
  const char next = longer[shorter.size()];
  return next == '.' || next == '[';
}

}  // namespace digihyd
