#pragma once
// The adaptive gain table of MBC and MBDC (controllers.md §5, thesis Table 4): the gains of
// the velocity request (mbdc/velocity_request.h) scheduled over the operating point,
//
//   keys   lift (the event's max lift), engine speed, load dp_evo = p_cyl - p_port at the
//          opening start (the gas force the opening works against)
//   gains  Kp open/close, Kff open/close, start velocity
//
// multilinearly interpolated between the grid nodes and clamped at its edges (no
// extrapolation): with corner weights w_c = prod_k (f_k or 1 - f_k) of the cell holding the
// point, g = sum_c w_c g_c, which is exact at the nodes and linear along every edge. An axis
// with one value is a constant along that key. The rows must form a complete grid over their
// distinct keys (each combination exactly once, any order). Lookup allocates nothing.

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace digihyd {

class ConfigNode;

struct ModelBasedGains {
  double kp_open_per_s = 130.0;  // (m/s) of velocity request per m of position error
  double kp_close_per_s = 95.0;
  double kff_open = 0.86;  // feedforward of the reference velocity
  double kff_close = 1.2;
  double start_velocity_m_s = 1.2;
};

inline constexpr int kScheduledGainCount = 5;
// The gains as an array, in the order of the struct (and of a schedule row's gain columns).
std::array<double, kScheduledGainCount> GainsAsArray(const ModelBasedGains& g);
ModelBasedGains GainsFromArray(const std::array<double, kScheduledGainCount>& a);

struct AdaptiveGainRow {
  double lift_m = 0.017;
  double rpm = 820.0;
  ModelBasedGains gains;
  double dp_evo_pa = 0.0;  // load key; rows of one dp_evo: the same gains at every load
};

class AdaptiveGainTable {
 public:
  // Throws InputError for an empty or incomplete grid, a repeated node, non-positive lift or
  // rpm, non-finite dp_evo, negative or non-finite gains ("adaptive gain table: row 3: ...").
  explicit AdaptiveGainTable(const std::vector<AdaptiveGainRow>& rows);
  // The default table of controllers.md §5 (lifts 8.5, 12.5, 17 mm at 400 and 820 rpm).
  static AdaptiveGainTable Default();
  static std::vector<AdaptiveGainRow> DefaultRows();

  // Multilinear interpolation; the keys are clamped into the table's range. No allocation.
  void Lookup(double lift_m, double rpm, double dp_evo_pa, ModelBasedGains* out) const;

  const std::vector<double>& lifts_m() const { return lifts_m_; }
  const std::vector<double>& rpms() const { return rpms_; }
  const std::vector<double>& dp_evos_pa() const { return dp_evos_pa_; }
  // The nodes as rows, lift-major then rpm then dp_evo (ascending).
  std::vector<AdaptiveGainRow> Rows() const;

 private:
  std::size_t Index(std::size_t il, std::size_t ir, std::size_t id) const {
    return (il * rpms_.size() + ir) * dp_evos_pa_.size() + id;
  }
  std::vector<double> lifts_m_, rpms_, dp_evos_pa_;  // sorted, distinct
  std::vector<ModelBasedGains> grid_;                // grid_[Index(i_lift, i_rpm, i_dp)]
};

// The `schedule` key of `section` (controller.schedule): rows of 8 plain numbers
//   [lift_mm, rpm, dp_evo_mpa, kp_open_per_s, kp_close_per_s, kff_open, kff_close,
//    start_velocity_m_s]
// forming a complete grid (AdaptiveGainTable). Throws ConfigError naming the file, line and key.
std::vector<AdaptiveGainRow> LoadGainSchedule(const ConfigNode& section, std::string_view key);
// The rows as that key's YAML value (flow rows, one a line, each line starting with `indent`),
// preceded by a comment line naming the columns.
std::string GainScheduleYaml(const std::vector<AdaptiveGainRow>& rows, const std::string& indent);
// One row as the flow sequence of LoadGainSchedule ("[17, 900, 2, 650, 300, 0.9, 0.85, 0.6]").
std::string GainScheduleRowText(const AdaptiveGainRow& row);

}  // namespace digihyd
