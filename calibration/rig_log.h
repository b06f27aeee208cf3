#pragma once
// Measured rig logs (rig-log-format.md): a CSV with metadata lines, read strictly through
// core/csv.h plus the rig-specific checks below, and a writer for the same format.
//
// Columns: time_s, position_m, p_supply_pa, p_a_pa, p_tank_pa and, for a valve-bank rig,
// cmd_p1..cmd_pN, cmd_t1..cmd_tM (N, M = the configured bank sizes); for a proportional rig
// `u` and optionally `spool_pos`. Optional: p_b_pa, crank_deg, rpm, p_cyl_pa.
//
// Malformed input -> one InputError naming file, line and column:
//   missing required column, duplicate column, command column beyond the configured bank,
//   wrong field count / non-numeric field / truncated last line / empty file (core/csv.h),
//   no samples, time not strictly increasing, command other than 0 or 1.
// Empty or "nan" fields are not errors: that sample is unusable for the signals that need it.
// Unknown columns are listed once in RigLog::unknown_columns and ignored.

#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace digihyd {

// The valve columns a log must carry; from the same YAML configuration the simulator uses.
struct RigLogLayout {
  int supply_valves = 3;      // cmd_p1 .. cmd_pN (P->A bank)
  int tank_valves = 3;        // cmd_t1 .. cmd_tM (A->T bank)
  bool proportional = false;  // true: columns u [, spool_pos] instead of cmd_*
};

struct RigLog {
  std::string file;
  std::map<std::string, std::string> metadata;  // "# key = value" lines
  RigLogLayout layout;
  std::vector<int> line;  // 1-based source line of each sample (0 when not read from a file)

  std::vector<double> time_s;
  std::vector<double> position_m;
  std::vector<double> p_supply_pa;
  std::vector<double> p_a_pa;
  std::vector<double> p_tank_pa;

  // Bank rig: commands [valve][sample], 0 or 1, in bank order. An empty/nan command field
  // holds the previous command (0 before the first) and clears command_known for the sample.
  std::vector<std::vector<std::uint8_t>> cmd_supply;
  std::vector<std::vector<std::uint8_t>> cmd_tank;
  std::vector<std::uint8_t> command_known;  // 1 where every command field was given

  // Proportional rig: spool demand and (optional, else empty) measured spool position.
  std::vector<double> u;
  std::vector<double> spool_pos;

  // Optional columns; empty when absent from the file.
  std::vector<double> p_b_pa;
  std::vector<double> crank_deg;
  std::vector<double> rpm;
  std::vector<double> p_cyl_pa;

  std::vector<std::string> unknown_columns;  // reported once, ignored

  std::size_t size() const { return time_s.size(); }
  // True when every signal chamber-A continuity needs is finite and the commands are known.
  bool UsableForChamberA(std::size_t k) const;
  // An empty log with the arrays of `layout` (commands sized per valve, no samples).
  static RigLog Empty(const RigLogLayout& layout);
  // Appends one sample (bank rig); supply_code/tank_code bit i = valve i + 1 open.
  void AppendBankSample(double t_s, double y_m, double p_supply, double p_a, double p_tank,
                        std::uint32_t supply_code, std::uint32_t tank_code);
};

// Name of a command column: CommandColumnName('p', 1) == "cmd_p1".
std::string CommandColumnName(char edge, int index_1_based);

RigLog ReadRigLog(const std::string& path, const RigLogLayout& layout);
RigLog ParseRigLog(const std::string& text, const std::string& name, const RigLogLayout& layout);

// Writes `log` in the rig-log format: metadata lines ("# key = value", `rig` and
// `sample_rate_hz` first when present), the header, then one row per sample. Optional columns
// are written when their arrays are non-empty. Throws InputError if the file cannot be written.
void WriteRigLog(const std::string& path, const RigLog& log);

}  // namespace digihyd
