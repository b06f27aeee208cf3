#include "study/operating_grid.h"

#include <cmath>

#include <fmt/format.h>

#include "core/config.h"
#include "core/csv.h"

namespace digihyd {

namespace {

// One column of a grid file: its point field, config key and accepted range.
struct GridColumn {
  const char* name;
  double OperatingPoint::*field;
  const char* key;
  double min, max;  // accepted values (min exclusive when min_exclusive)
  bool min_exclusive;
};

constexpr GridColumn kColumns[] = {
    {"lift_mm", &OperatingPoint::lift_mm, "profile.max_lift_mm", 0.0, 100.0, true},
    {"rpm", &OperatingPoint::rpm, "engine.rpm", 0.0, 10000.0, true},
    {"dp_evo_mpa", &OperatingPoint::dp_evo_mpa, "load.dp_evo_mpa", -10.0, 100.0, false},
    {"supply_pressure_mpa", &OperatingPoint::supply_pressure_mpa, "supply.supply_pressure_mpa", 0.0,
     100.0, true},
};

std::string Num(double v) { return fmt::format("{}", v); }

}  // namespace

std::string PointId(const OperatingPoint& p) {
  std::string id;
  for (const GridColumn& c : kColumns) {
    id += fmt::format("{}{}={}", id.empty() ? "" : ",", c.name, Num(p.*c.field));
  }
  return id;
}

std::string PointLabel(const OperatingPoint& p) {
  return fmt::format("{} mm, {} rpm, dp_evo {} MPa, {} MPa", Num(p.lift_mm), Num(p.rpm),
                     Num(p.dp_evo_mpa), Num(p.supply_pressure_mpa));
}

std::vector<ConfigOverride> PointOverrides(const OperatingPoint& p) {
  std::vector<ConfigOverride> v;
  for (const GridColumn& c : kColumns) v.push_back({c.key, Num(p.*c.field)});
  return v;
}

OperatingGrid DefaultGrid() {
  OperatingGrid g;
  g.name = "default";
  for (double lift : {8.5, 12.5, 17.0}) {
    for (double rpm : {400.0, 820.0, 900.0}) {
      for (double dp : {0.0, 1.4, 2.8}) {
        for (double supply : {22.0, 25.0, 28.0}) {
          g.points.push_back({lift, rpm, dp, supply});
          g.origins.push_back(fmt::format("grid default #{}", g.points.size()));
        }
      }
    }
  }
  return g;
}

OperatingGrid SmallGrid() {
  OperatingGrid g;
  g.name = "small";
  g.points = {{8.5, 900.0, 0.0, 22.0},
              {8.5, 400.0, 2.8, 28.0},
              {17.0, 400.0, 0.0, 28.0},
              {17.0, 900.0, 2.8, 22.0}};
  for (std::size_t i = 0; i < g.points.size(); ++i) {
    g.origins.push_back(fmt::format("grid small #{}", i + 1));
  }
  return g;
}

OperatingGrid BetweenGrid() {
  OperatingGrid g;
  g.name = "between";
  auto add = [&g](double lift, double rpm, double dp, double supply) {
    g.points.push_back({lift, rpm, dp, supply});
    g.origins.push_back(fmt::format("grid between #{}", g.points.size()));
  };
  for (double lift : {8.5, 12.5, 17.0}) {
    for (double rpm : {450.0, 550.0, 650.0, 750.0, 860.0}) {
      for (double dp : {0.0, 1.4, 2.8}) {
        for (double supply : {22.0, 25.0, 28.0}) add(lift, rpm, dp, supply);
      }
    }
  }
  for (double lift : {10.5, 14.75}) {
    for (double rpm : {400.0, 820.0, 900.0}) {
      for (double dp : {0.7, 2.1}) {
        for (double supply : {22.0, 28.0}) add(lift, rpm, dp, supply);
      }
    }
  }
  return g;
}

OperatingGrid ReadGridFile(const std::string& path) {
  const CsvTable t = ReadCsvFile(path);
  std::vector<int> col(std::size(kColumns), -1);
  std::string expected;
  for (const GridColumn& c : kColumns) {
    if (!expected.empty()) expected += ',';
    expected += c.name;
  }
  for (std::size_t j = 0; j < t.columns.size(); ++j) {
    bool known = false;
    for (std::size_t k = 0; k < std::size(kColumns); ++k) {
      if (t.columns[j] == kColumns[k].name) {
        known = true;
        col[k] = static_cast<int>(j);
      }
    }
    if (!known) {
      throw InputError(fmt::format("{}:{}: column {} ({}): unknown column (expected the header {})",
                                   path, t.header_line, j + 1, t.columns[j], expected));
    }
  }
  for (std::size_t k = 0; k < std::size(kColumns); ++k) {
    if (col[k] < 0) {
      throw InputError(fmt::format("{}:{}: missing column {} (expected the header {})", path,
                                   t.header_line, kColumns[k].name, expected));
    }
  }
  OperatingGrid g;
  g.name = path;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const int line = t.LineOfRow(i);
    OperatingPoint p;
    for (std::size_t k = 0; k < std::size(kColumns); ++k) {
      const GridColumn& c = kColumns[k];
      const double v = t.rows[i][static_cast<std::size_t>(col[k])];
      const bool low = c.min_exclusive ? !(v > c.min) : !(v >= c.min);
      if (!std::isfinite(v) || low || v > c.max) {
        throw InputError(
            fmt::format("{}:{}: column {} ({}): expected a number {} {} and <= {}, got {}", path,
                        line, col[k] + 1, c.name, c.min_exclusive ? ">" : ">=", Num(c.min),
                        Num(c.max), std::isfinite(v) ? Num(v) : "nothing"));
      }
      p.*c.field = v;
    }
    for (std::size_t e = 0; e < g.points.size(); ++e) {
      if (g.points[e] == p) {
        throw InputError(
            fmt::format("{}:{}: point {} repeats {}", path, line, PointLabel(p), g.origins[e]));
      }
    }
    g.points.push_back(p);
    g.origins.push_back(fmt::format("{}:{}", path, line));
  }
  if (g.points.empty()) {
    throw InputError(
        fmt::format("{}: no operating points (expected the header {} and one point "
                    "per line)",
                    path, expected));
  }
  return g;
}

OperatingGrid LoadGrid(const std::string& spec) {
  if (spec == "default") return DefaultGrid();
  if (spec == "small") return SmallGrid();
  if (spec == "between") return BetweenGrid();
  return ReadGridFile(spec);
}

void CheckConfigTakesOperatingPoints(const std::string& yaml_text, const std::string& name) {
  const ConfigNode root = ConfigNode::FromString(yaml_text, name);
  const ConfigNode profile = root.Section("profile");
  if (profile.String("kind", "polynomial") != "polynomial") {
    profile.Fail("kind",
                 "'polynomial' (an operating point sets profile.max_lift_mm, which only "
                 "the polynomial profile uses)");
  }
  const ConfigNode load = root.Section("load");
  if (load.String("kind", "generated") != "generated") {
    load.Fail("kind",
              "'generated' (an operating point sets load.dp_evo_mpa, which only the "
              "generated load uses)");
  }
}

}  // namespace digihyd
