#include "calibration/rig_log.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <string_view>

#include "core/config.h"
#include "core/csv.h"

namespace digihyd {
namespace {

constexpr const char* kTime = "time_s";
constexpr const char* kPosition = "position_m";
constexpr const char* kSupply = "p_supply_pa";
constexpr const char* kChamberA = "p_a_pa";
constexpr const char* kTank = "p_tank_pa";
constexpr const char* kOptional[] = {"p_b_pa", "crank_deg", "rpm", "p_cyl_pa"};

[[noreturn]] void Fail(const std::string& file, int line, int column_1_based,
                       const std::string& column_name, const std::string& what) {
  std::string message = file + ":" + std::to_string(line) + ": ";
  if (column_1_based > 0) {
    message += "column " + std::to_string(column_1_based) + " (" + column_name + "): ";
  } else if (!column_name.empty()) {
    message += "column '" + column_name + "': ";
  }
  throw InputError(message + what);
}

std::string Describe(const RigLogLayout& layout) {
  if (layout.proportional) return "a proportional-valve rig (columns u [, spool_pos])";
  return "a " + std::to_string(layout.supply_valves) + "+" + std::to_string(layout.tank_valves) +
         " valve-bank rig";
}

// Parses "cmd_p7" -> ('p', 7); false if `name` is not a command column name.
bool ParseCommandColumn(std::string_view name, char* edge, int* index) {
  if (name.size() < 6 || name.substr(0, 4) != "cmd_") return false;
  const char e = name[4];
  if (e != 'p' && e != 't') return false;
  int value = 0;
  for (std::size_t i = 5; i < name.size(); ++i) {
    if (name[i] < '0' || name[i] > '9') return false;
    if (value > 100000) return false;
    value = value * 10 + (name[i] - '0');
  }
  if (value < 1 || name[5] == '0') return false;
  *edge = e;
  *index = value;
  return true;
}

}  // namespace

std::string CommandColumnName(char edge, int index_1_based) {
  return std::string("cmd_") + edge + std::to_string(index_1_based);
}

bool RigLog::UsableForChamberA(std::size_t k) const {
  if (!command_known.empty() && !command_known[k]) return false;
  return std::isfinite(time_s[k]) && std::isfinite(position_m[k]) &&
         std::isfinite(p_supply_pa[k]) && std::isfinite(p_a_pa[k]) && std::isfinite(p_tank_pa[k]);
}

RigLog RigLog::Empty(const RigLogLayout& layout) {
  RigLog log;
  log.layout = layout;
  if (!layout.proportional) {
    log.cmd_supply.assign(static_cast<std::size_t>(layout.supply_valves), {});
    log.cmd_tank.assign(static_cast<std::size_t>(layout.tank_valves), {});
  }
  return log;
}

void RigLog::AppendBankSample(double t_s, double y_m, double p_supply, double p_a, double p_tank,
                              std::uint32_t supply_code, std::uint32_t tank_code) {
  line.push_back(0);
  time_s.push_back(t_s);
  position_m.push_back(y_m);
  p_supply_pa.push_back(p_supply);
  p_a_pa.push_back(p_a);
  p_tank_pa.push_back(p_tank);
  for (std::size_t i = 0; i < cmd_supply.size(); ++i) {
    cmd_supply[i].push_back(static_cast<std::uint8_t>((supply_code >> i) & 1u));
  }
  for (std::size_t i = 0; i < cmd_tank.size(); ++i) {
    cmd_tank[i].push_back(static_cast<std::uint8_t>((tank_code >> i) & 1u));
  }
  command_known.push_back(1);
}

RigLog ParseRigLog(const std::string& text, const std::string& name, const RigLogLayout& layout) {
  if (!layout.proportional && (layout.supply_valves < 1 || layout.tank_valves < 1)) {
    throw InputError(name + ": rig log layout needs at least one valve per bank, got " +
                     std::to_string(layout.supply_valves) + "+" +
                     std::to_string(layout.tank_valves));
  }
  const CsvTable table = ParseCsv(text, name);  // field count, numbers, truncation, empty file
  const int header = table.header_line;
  const std::vector<std::string>& columns = table.columns;

  // Header checks: duplicates, command columns beyond the configured banks.
  std::set<std::string> seen;
  for (std::size_t j = 0; j < columns.size(); ++j) {
    const int col = static_cast<int>(j) + 1;
    if (!seen.insert(columns[j]).second) {
      Fail(name, header, col, columns[j], "duplicate column");
    }
    char edge = 0;
    int index = 0;
    if (ParseCommandColumn(columns[j], &edge, &index)) {
      if (layout.proportional) {
        Fail(name, header, col, columns[j],
             "valve-bank command column in a log for " + Describe(layout));
      }
      const int count = edge == 'p' ? layout.supply_valves : layout.tank_valves;
      if (index > count) {
        Fail(name, header, col, columns[j],
             "command column beyond the configured " + std::string(edge == 'p' ? "P->A" : "A->T") +
                 " bank of " + std::to_string(count) + " valves (" + Describe(layout) + ")");
      }
    }
  }

  RigLog log = RigLog::Empty(layout);
  log.file = name;
  log.metadata = table.metadata;
  std::vector<std::uint8_t> used(columns.size(), 0);

  auto require = [&](const std::string& column) {
    const int j = table.ColumnIndex(column);
    if (j < 0) {
      Fail(name, header, 0, column,
           "missing required column (a log for " + Describe(layout) + " needs it)");
    }
    used[static_cast<std::size_t>(j)] = 1;
    return j;
  };
  const int j_time = require(kTime);
  const int j_position = require(kPosition);
  const int j_supply = require(kSupply);
  const int j_chamber = require(kChamberA);
  const int j_tank = require(kTank);
  std::vector<int> j_cmd_supply, j_cmd_tank;
  int j_u = -1, j_spool = -1;
  if (layout.proportional) {
    j_u = require("u");
    j_spool = table.ColumnIndex("spool_pos");
    if (j_spool >= 0) used[static_cast<std::size_t>(j_spool)] = 1;
  } else {
    for (int i = 1; i <= layout.supply_valves; ++i) {
      j_cmd_supply.push_back(require(CommandColumnName('p', i)));
    }
    for (int i = 1; i <= layout.tank_valves; ++i) {
      j_cmd_tank.push_back(require(CommandColumnName('t', i)));
    }
  }
  int j_optional[4];
  std::vector<double>* optional_target[4] = {&log.p_b_pa, &log.crank_deg, &log.rpm, &log.p_cyl_pa};
  for (int o = 0; o < 4; ++o) {
    j_optional[o] = table.ColumnIndex(kOptional[o]);
    if (j_optional[o] >= 0) used[static_cast<std::size_t>(j_optional[o])] = 1;
  }
  for (std::size_t j = 0; j < columns.size(); ++j) {
    if (!used[j]) log.unknown_columns.push_back(columns[j]);
  }

  const std::size_t n = table.rows.size();
  if (n == 0) {
    Fail(name, header, 0, "", "rig log has a header but no samples");
  }
  log.line.reserve(n);
  log.time_s.reserve(n);
  log.position_m.reserve(n);
  log.p_supply_pa.reserve(n);
  log.p_a_pa.reserve(n);
  log.p_tank_pa.reserve(n);
  log.command_known.reserve(n);

  double last_time = -std::numeric_limits<double>::infinity();
  int last_time_line = 0;
  std::vector<std::uint8_t> held_supply(j_cmd_supply.size(), 0), held_tank(j_cmd_tank.size(), 0);

  auto read_command = [&](const std::vector<double>& row, int j, int line, std::uint8_t* held,
                          bool* known) {
    const double v = row[static_cast<std::size_t>(j)];
    if (std::isnan(v)) {
      *known = false;  // unusable sample; the command is assumed held
      return;
    }
    if (v != 0.0 && v != 1.0) {
      Fail(name, line, j + 1, columns[static_cast<std::size_t>(j)],
           "a valve command must be 0 or 1, got " + std::to_string(v));
    }
    *held = static_cast<std::uint8_t>(v);
  };

  for (std::size_t r = 0; r < n; ++r) {
    const std::vector<double>& row = table.rows[r];
    const int line = table.LineOfRow(r);
    const double t = row[static_cast<std::size_t>(j_time)];
    if (std::isinf(t)) {
      Fail(name, line, j_time + 1, kTime, "time must be finite");
    }
    if (!std::isnan(t)) {
      if (!(t > last_time)) {
        Fail(name, line, j_time + 1, kTime,
             "time must be strictly increasing: " + std::to_string(t) + " s does not follow " +
                 std::to_string(last_time) + " s on line " + std::to_string(last_time_line));
      }
      last_time = t;
      last_time_line = line;
    }
    log.line.push_back(line);
    log.time_s.push_back(t);
    log.position_m.push_back(row[static_cast<std::size_t>(j_position)]);
    log.p_supply_pa.push_back(row[static_cast<std::size_t>(j_supply)]);
    log.p_a_pa.push_back(row[static_cast<std::size_t>(j_chamber)]);
    log.p_tank_pa.push_back(row[static_cast<std::size_t>(j_tank)]);
    bool known = true;
    for (std::size_t i = 0; i < j_cmd_supply.size(); ++i) {
      read_command(row, j_cmd_supply[i], line, &held_supply[i], &known);
      log.cmd_supply[i].push_back(held_supply[i]);
    }
    for (std::size_t i = 0; i < j_cmd_tank.size(); ++i) {
      read_command(row, j_cmd_tank[i], line, &held_tank[i], &known);
      log.cmd_tank[i].push_back(held_tank[i]);
    }
    log.command_known.push_back(known ? 1 : 0);
    if (j_u >= 0) log.u.push_back(row[static_cast<std::size_t>(j_u)]);
    if (j_spool >= 0) log.spool_pos.push_back(row[static_cast<std::size_t>(j_spool)]);
    for (int o = 0; o < 4; ++o) {
      if (j_optional[o] >= 0) {
        optional_target[o]->push_back(row[static_cast<std::size_t>(j_optional[o])]);
      }
    }
  }
  if (!std::isfinite(last_time)) {
    Fail(name, header, j_time + 1, kTime, "no sample has a time");
  }
  return log;
}

RigLog ReadRigLog(const std::string& path, const RigLogLayout& layout) {
  // One code path for files and strings: read the bytes, then ParseRigLog (whose ParseCsv
  // does the empty-file and truncated-line checks).
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) throw InputError(path + ": cannot open rig log for reading");
  std::string text;
  char buffer[1 << 16];
  std::size_t got = 0;
  while ((got = std::fread(buffer, 1, sizeof(buffer), f)) > 0) text.append(buffer, got);
  std::fclose(f);
  return ParseRigLog(text, path, layout);
}

void WriteRigLog(const std::string& path, const RigLog& log) {
  const std::size_t n = log.size();
  auto check_size = [&](const std::vector<double>& v, const char* what) {
    if (!v.empty() && v.size() != n) {
      throw InputError(path + ": rig log column '" + std::string(what) + "' has " +
                       std::to_string(v.size()) + " samples, time_s has " + std::to_string(n));
    }
  };
  check_size(log.position_m, kPosition);
  check_size(log.p_supply_pa, kSupply);
  check_size(log.p_a_pa, kChamberA);
  check_size(log.p_tank_pa, kTank);
  if (log.position_m.size() != n || log.p_supply_pa.size() != n || log.p_a_pa.size() != n ||
      log.p_tank_pa.size() != n) {
    throw InputError(path + ": rig log is missing a required signal");
  }

  std::vector<std::string> columns = {kTime, kPosition, kSupply, kChamberA, kTank};
  std::vector<const std::vector<double>*> signals = {&log.time_s, &log.position_m, &log.p_supply_pa,
                                                     &log.p_a_pa, &log.p_tank_pa};
  if (log.layout.proportional) {
    check_size(log.u, "u");
    if (log.u.size() != n) throw InputError(path + ": proportional rig log without 'u'");
    columns.push_back("u");
    signals.push_back(&log.u);
    check_size(log.spool_pos, "spool_pos");
    if (!log.spool_pos.empty()) {
      columns.push_back("spool_pos");
      signals.push_back(&log.spool_pos);
    }
  }
  const std::size_t first_command = columns.size();
  if (!log.layout.proportional) {
    for (std::size_t i = 0; i < log.cmd_supply.size(); ++i) {
      if (log.cmd_supply[i].size() != n) throw InputError(path + ": command column size");
      columns.push_back(CommandColumnName('p', static_cast<int>(i) + 1));
    }
    for (std::size_t i = 0; i < log.cmd_tank.size(); ++i) {
      if (log.cmd_tank[i].size() != n) throw InputError(path + ": command column size");
      columns.push_back(CommandColumnName('t', static_cast<int>(i) + 1));
    }
  }
  const std::size_t after_commands = columns.size();
  const std::vector<double>* optional_source[4] = {&log.p_b_pa, &log.crank_deg, &log.rpm,
                                                   &log.p_cyl_pa};
  std::vector<const std::vector<double>*> optional_signals;
  for (int o = 0; o < 4; ++o) {
    check_size(*optional_source[o], kOptional[o]);
    if (!optional_source[o]->empty()) {
      columns.push_back(kOptional[o]);
      optional_signals.push_back(optional_source[o]);
    }
  }

  std::vector<std::string> comments;
  for (const char* key : {"rig", "sample_rate_hz"}) {
    auto it = log.metadata.find(key);
    if (it != log.metadata.end()) comments.push_back(it->first + " = " + it->second);
  }
  for (const auto& [key, value] : log.metadata) {
    if (key == "rig" || key == "sample_rate_hz") continue;
    comments.push_back(key + " = " + value);
  }

  CsvWriter writer(path, columns, comments);
  std::vector<double> row(columns.size());
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t j = 0; j < signals.size(); ++j) row[j] = (*signals[j])[k];
    std::size_t j = first_command;
    for (const auto& c : log.cmd_supply) row[j++] = c[k];
    for (const auto& c : log.cmd_tank) row[j++] = c[k];
    j = after_commands;
    for (const auto* s : optional_signals) row[j++] = (*s)[k];
    writer.WriteRow(row.data());
  }
  writer.Close();
}

}  // namespace digihyd
