#include "study/sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <set>

#include <fmt/format.h>

#include "core/config.h"
#include "core/gnuplot.h"

namespace digihyd {

namespace {

using nlohmann::json;

// One metric of sweep.csv: the sum of these CycleMetricsJson entries (JSON pointers), averaged
// over the recorded cycles.
struct SweepMetric {
  const char* name;
  std::vector<const char*> pointers;
};

const std::vector<SweepMetric>& Metrics() {
  static const std::vector<SweepMetric> m = {
      {"max_abs_tracking_error_m", {"/max_abs_tracking_error_m"}},
      {"rms_tracking_error_m", {"/rms_tracking_error_m"}},
      {"max_lift_m", {"/max_lift_m"}},
      {"opening_duration_s", {"/opening_duration_s"}},
      {"closing_duration_s", {"/closing_duration_s"}},
      {"seating_velocity_m_s", {"/seating_velocity_m_s"}},
      {"requirements_met", {"/requirements/met"}},
      {"pump_energy_j", {"/energy/pump_j"}},
      {"system_efficiency", {"/energy_per_event/efficiency"}},
      {"balance_relative", {"/energy/balance_relative"}},
      {"loss_supply_edge_j", {"/energy/loss_supply_edge_j"}},
      {"loss_tank_edge_j", {"/energy/loss_tank_edge_j"}},
      {"loss_supply_edge_b_j",
       {"/energy_per_event/opening/loss_supply_edge_b_j",
        "/energy_per_event/closing/loss_supply_edge_b_j"}},
      {"loss_tank_edge_b_j",
       {"/energy_per_event/opening/loss_tank_edge_b_j",
        "/energy_per_event/closing/loss_tank_edge_b_j"}},
      {"loss_relief_j", {"/energy/loss_relief_j"}},
      {"loss_pipes_j", {"/energy/loss_pipes_j"}},
      {"friction_j", {"/energy/friction_j"}},
      {"contact_damping_j", {"/energy/contact_damping_j"}},
      {"line_loss_actuator_j",
       {"/energy_per_event/opening/line_loss_j/actuator_line",
        "/energy_per_event/closing/line_loss_j/actuator_line"}},
      {"line_loss_pump_j",
       {"/energy_per_event/opening/line_loss_j/pump_line",
        "/energy_per_event/closing/line_loss_j/pump_line"}},
      {"line_loss_tank_j",
       {"/energy_per_event/opening/line_loss_j/tank_line",
        "/energy_per_event/closing/line_loss_j/tank_line"}},
      {"line_loss_chamber_b_j",
       {"/energy_per_event/opening/line_loss_j/chamber_b_line",
        "/energy_per_event/closing/line_loss_j/chamber_b_line"}},
      {"opening_pump_j", {"/energy_per_event/opening/pump_j"}},
      {"opening_hydraulic_j", {"/energy_per_event/opening/hydraulic_in_a_j"}},
      {"opening_efficiency", {"/energy_per_event/opening/efficiency"}},
      {"opening_share_supply_edge", {"/energy_per_event/opening/share_supply_edge"}},
      {"opening_share_tank_edge", {"/energy_per_event/opening/share_tank_edge"}},
      {"opening_share_supply_edge_b", {"/energy_per_event/opening/share_supply_edge_b"}},
      {"opening_share_tank_edge_b", {"/energy_per_event/opening/share_tank_edge_b"}},
      {"opening_loss_relief_j", {"/energy_per_event/opening/loss_relief_j"}},
      {"opening_mechanical_accel_j", {"/energy_per_event/opening/mechanical_accel_j"}},
      {"opening_recoverable_decel_j", {"/energy_per_event/opening/recoverable_decel_j"}},
      {"closing_pump_j", {"/energy_per_event/closing/pump_j"}},
      {"closing_hydraulic_j", {"/energy_per_event/closing/hydraulic_in_b_j"}},
      {"closing_efficiency", {"/energy_per_event/closing/efficiency"}},
      {"closing_share_supply_edge", {"/energy_per_event/closing/share_supply_edge"}},
      {"closing_share_tank_edge", {"/energy_per_event/closing/share_tank_edge"}},
      {"closing_share_supply_edge_b", {"/energy_per_event/closing/share_supply_edge_b"}},
      {"closing_share_tank_edge_b", {"/energy_per_event/closing/share_tank_edge_b"}},
      {"closing_loss_relief_j", {"/energy_per_event/closing/loss_relief_j"}},
      {"closing_mechanical_accel_j", {"/energy_per_event/closing/mechanical_accel_j"}},
      {"closing_recoverable_decel_j", {"/energy_per_event/closing/recoverable_decel_j"}},
  };
  return m;
}

std::string Trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string_view::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return std::string(s.substr(b, e - b + 1));
}

bool IsNumber(const std::string& s) {
  if (s.empty()) return false;
  char* end = nullptr;
  std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size();
}

double NumberOr(const std::string& s, double fallback) {
  return IsNumber(s) ? std::strtod(s.c_str(), nullptr) : fallback;
}

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string Number(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : ""; }

// The value of `key` in a case ("" when the case leaves it at the base).
std::string CaseValue(const SweepCase& c, const std::string& key) {
  for (const ConfigOverride& o : c.overrides) {
    if (o.key == key) return o.value;
  }
  return "";
}

std::string GnuplotText(const std::string& s) {
  std::string q;
  for (char c : s) {
    q += c == '\'' ? std::string("''") : std::string(1, c);
  }
  return "'" + q + "'";
}

}  // namespace

bool SweepAxis::Numeric() const { return std::all_of(values.begin(), values.end(), IsNumber); }

SweepAxis ParseSweepAxis(std::string_view text) {
  const auto eq = text.find('=');
  SweepAxis a;
  a.key = Trim(text.substr(0, eq == std::string_view::npos ? text.size() : eq));
  if (eq == std::string_view::npos || a.key.empty()) {
    throw InputError(fmt::format("--vary '{}': expected KEY=v1,v2,...", text));
  }
  ParseConfigOverride(a.key + "=0");  // a malformed key path, named by the override
  const std::string_view list = text.substr(eq + 1);
  int depth = 0;
  std::string cur;
  auto flush = [&] {
    const std::string v = Trim(cur);
    if (v.empty()) throw InputError(fmt::format("--vary {}: empty value in '{}'", a.key, list));
    if (std::find(a.values.begin(), a.values.end(), v) != a.values.end()) {
      throw InputError(fmt::format("--vary {}: value {} given twice", a.key, v));
    }
    a.values.push_back(v);
    cur.clear();
  };
  for (char c : list) {
    if (c == '[' || c == '{') ++depth;
    if (c == ']' || c == '}') --depth;
    if (c == ',' && depth == 0) {
      flush();
    } else {
      cur += c;
    }
  }
  flush();
  return a;
}

std::vector<SweepCase> SweepCases(const std::vector<SweepAxis>& axes, bool full_factorial) {
  if (axes.empty()) throw InputError("sweep: give at least one --vary KEY=v1,v2,...");
  std::set<std::string> keys;
  for (const SweepAxis& a : axes) {
    if (!keys.insert(a.key).second) {
      throw InputError(fmt::format("--vary {}: the key is varied twice", a.key));
    }
  }
  std::vector<SweepCase> cases;
  if (!full_factorial) {
    for (const SweepAxis& a : axes) {
      for (const std::string& v : a.values) {
        cases.push_back({a.key + "=" + v, {ConfigOverride{a.key, v}}});
      }
    }
    return cases;
  }
  std::vector<std::size_t> index(axes.size(), 0);
  while (true) {
    SweepCase c;
    for (std::size_t i = 0; i < axes.size(); ++i) {
      const ConfigOverride o{axes[i].key, axes[i].values[index[i]]};
      c.id += (i ? ";" : "") + o.Text();
      c.overrides.push_back(o);
    }
    cases.push_back(std::move(c));
    std::size_t i = axes.size();
    while (i > 0 && ++index[i - 1] == axes[i - 1].values.size()) index[--i] = 0;
    if (i == 0) break;
  }
  return cases;
}

const std::vector<std::string>& SweepMetricNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const SweepMetric& m : Metrics()) n.emplace_back(m.name);
    return n;
  }();
  return names;
}

void CheckSweepMetricNames(const std::vector<std::string>& names) {
  const std::vector<std::string>& known = SweepMetricNames();
  for (const std::string& n : names) {
    if (std::find(known.begin(), known.end(), n) != known.end()) continue;
    std::string list;
    for (const std::string& k : known) list += (list.empty() ? "" : ", ") + k;
    throw InputError(fmt::format("--plot: unknown metric '{}' (expected one of: {})", n, list));
  }
}

std::vector<std::string> SweepCycleMetrics() {
  return {"max_abs_tracking_error_m", "rms_tracking_error_m", "max_lift_m",   "opening_duration_s",
          "closing_duration_s",       "seating_velocity_m_s", "requirements", "energy",
          "energy_per_event"};
}

std::vector<double> SweepMetricValues(const json& result) {
  std::vector<double> out;
  const json& cycles = result.at("per_cycle");
  for (const SweepMetric& m : Metrics()) {
    double sum = 0.0;
    int n = 0;
    for (const json& c : cycles) {
      double v = 0.0;
      bool finite = true;
      for (const char* p : m.pointers) {
        const json::json_pointer ptr(p);
        if (!c.contains(ptr) || !(c.at(ptr).is_number() || c.at(ptr).is_boolean())) {
          finite = false;
          break;
        }
        v += c.at(ptr).is_boolean() ? (c.at(ptr).get<bool>() ? 1.0 : 0.0) : c.at(ptr).get<double>();
      }
      if (finite && std::isfinite(v)) {
        sum += v;
        ++n;
      }
    }
    out.push_back(n > 0 ? sum / n : std::nan(""));
  }
  return out;
}

std::string SweepCsvHeader(const std::vector<SweepAxis>& axes) {
  std::string h = "id";
  for (const SweepAxis& a : axes) h += "," + CsvField(a.key);
  h += ",status";
  for (const std::string& m : SweepMetricNames()) h += "," + m;
  return h + ",error\n";
}

std::string SweepCsvRow(const std::vector<SweepAxis>& axes, const SweepCase& c,
                        const JobRecord& record) {
  std::string row = CsvField(c.id);
  for (const SweepAxis& a : axes) row += "," + CsvField(CaseValue(c, a.key));
  row += record.ok ? ",ok" : ",failed";
  if (record.ok) {
    for (double v : SweepMetricValues(record.result)) row += "," + Number(v);
  } else {
    row += std::string(SweepMetricNames().size(), ',');
  }
  return row + "," + CsvField(record.ok ? "" : record.error) + "\n";
}

std::string SweepPlotScript(const std::vector<SweepAxis>& axes, bool full_factorial,
                            const std::vector<SweepCase>& cases,
                            const std::vector<const JobRecord*>& records,
                            const std::vector<std::string>& metrics, const std::string& dir) {
  const std::vector<std::string>& names = SweepMetricNames();
  std::vector<std::vector<double>> values(cases.size());
  for (std::size_t i = 0; i < cases.size(); ++i) {
    if (records[i] != nullptr && records[i]->ok) values[i] = SweepMetricValues(records[i]->result);
  }
  // Data block of one line: (x, label, y) per case of `members`, sorted by x.
  auto block = [&](const std::string& name, const SweepAxis& axis,
                   const std::vector<std::size_t>& members, std::size_t metric) {
    std::vector<std::tuple<double, std::string, double>> rows;
    for (std::size_t i : members) {
      if (values[i].empty()) continue;
      const std::string v = CaseValue(cases[i], axis.key);
      const auto pos = std::find(axis.values.begin(), axis.values.end(), v) - axis.values.begin();
      const double x = axis.Numeric() ? NumberOr(v, 0.0) : static_cast<double>(pos);
      rows.emplace_back(x, v, values[i][metric]);
    }
    std::sort(rows.begin(), rows.end(),
              [](const auto& a, const auto& b) { return std::get<0>(a) < std::get<0>(b); });
    std::string s = fmt::format("${} << EOD\n", name);
    for (const auto& [x, label, y] : rows) {
      s += fmt::format("{:.9g} \"{}\" {}\n", x, label, std::isfinite(y) ? Number(y) : "NaN");
    }
    return s + "EOD\n";
  };
  auto using_clause = [](const SweepAxis& a) {
    return a.Numeric() ? std::string("using 1:3") : std::string("using 1:3:xtic(2)");
  };
  std::string s;
  for (const std::string& metric : metrics) {
    const std::size_t mi = std::find(names.begin(), names.end(), metric) - names.begin();
    const int panels = full_factorial ? 1 : static_cast<int>(axes.size());
    s += "reset\n";
    s += fmt::format("set terminal pngcairo noenhanced size {},450 font ',10'\n",
                     full_factorial ? 900 : 200 + 450 * panels);
    s += fmt::format("set output {}\n", GnuplotQuote(dir + "/sweep_" + metric + ".png"));
    s += "set grid\nset datafile missing 'NaN'\n";
    if (!full_factorial) {
      s += fmt::format("set multiplot layout 1,{} title {}\n", panels, GnuplotText(metric));
      for (std::size_t a = 0; a < axes.size(); ++a) {
        std::vector<std::size_t> members;
        for (std::size_t i = 0; i < cases.size(); ++i) {
          if (!CaseValue(cases[i], axes[a].key).empty()) members.push_back(i);
        }
        const std::string name = fmt::format("A{}", a);
        s += block(name, axes[a], members, mi);
        s += fmt::format("set xlabel {}\nset ylabel {}\n", GnuplotText(axes[a].key),
                         GnuplotText(metric));
        s += fmt::format("plot ${} {} w lp pt 7 notitle\n", name, using_clause(axes[a]));
      }
      s += "unset multiplot\nset output\n";
      continue;
    }
    // Full factorial: the first axis on x, one line per combination of the others.
    std::map<std::string, std::vector<std::size_t>> groups;
    std::vector<std::string> order;
    for (std::size_t i = 0; i < cases.size(); ++i) {
      std::string label;
      for (std::size_t a = 1; a < axes.size(); ++a) {
        label += (label.empty() ? "" : ", ") + axes[a].key + "=" + CaseValue(cases[i], axes[a].key);
      }
      if (!groups.count(label)) order.push_back(label);
      groups[label].push_back(i);
    }
    std::string plot = "plot ";
    for (std::size_t g = 0; g < order.size(); ++g) {
      const std::string name = fmt::format("G{}", g);
      s += block(name, axes[0], groups[order[g]], mi);
      plot += fmt::format("{}${} {} w lp pt 7 title {}", g ? ", " : "", name, using_clause(axes[0]),
                          order[g].empty() ? "''" : GnuplotText(order[g]));
    }
    s += fmt::format("set title {}\nset xlabel {}\nset ylabel {}\nset key outside right\n",
                     GnuplotText(metric), GnuplotText(axes[0].key), GnuplotText(metric));
    s += plot + "\nset output\n";
  }
  return s;
}

}  // namespace digihyd
