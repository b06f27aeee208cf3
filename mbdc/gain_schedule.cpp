#include "mbdc/gain_schedule.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <fmt/format.h>

#include "core/config.h"

namespace digihyd {
namespace {

[[noreturn]] void Bad(const std::string& what) { throw InputError("adaptive gain table: " + what); }

// Index i of the interval [x_i, x_{i+1}] holding x (clamped) and the weight of x_{i+1}; for a
// single value i = 0 and f = 0.
void Bracket(const std::vector<double>& xs, double x, std::size_t* i, double* f) {
  const std::size_t n = xs.size();
  if (n == 1 || x <= xs.front()) {
    *i = 0;
    *f = 0.0;
    return;
  }
  if (x >= xs.back()) {
    *i = n - 2;
    *f = 1.0;
    return;
  }
  std::size_t k = 0;
  while (k + 2 < n && x > xs[k + 1]) ++k;
  *i = k;
  *f = (x - xs[k]) / (xs[k + 1] - xs[k]);
}

void AddDistinct(std::vector<double>* xs, double x) {
  if (std::find(xs->begin(), xs->end(), x) == xs->end()) xs->push_back(x);
}

std::size_t Position(const std::vector<double>& xs, double x) {
  return static_cast<std::size_t>(std::lower_bound(xs.begin(), xs.end(), x) - xs.begin());
}

std::string Node(const AdaptiveGainRow& r) {
  return fmt::format("lift {} mm, {} rpm, dp_evo {} MPa", r.lift_m * 1e3, r.rpm,
                     r.dp_evo_pa * 1e-6);
}

}  // namespace

std::array<double, kScheduledGainCount> GainsAsArray(const ModelBasedGains& g) {
  return {g.kp_open_per_s, g.kp_close_per_s, g.kff_open, g.kff_close, g.start_velocity_m_s};
}

ModelBasedGains GainsFromArray(const std::array<double, kScheduledGainCount>& a) {
  return {a[0], a[1], a[2], a[3], a[4]};
}

AdaptiveGainTable::AdaptiveGainTable(const std::vector<AdaptiveGainRow>& rows) {
  if (rows.empty()) Bad("needs at least one row");
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const AdaptiveGainRow& row = rows[r];
    const std::string where = "row " + std::to_string(r + 1) + ": ";
    if (!(row.lift_m > 0.0) || !std::isfinite(row.lift_m)) Bad(where + "lift must be > 0 m");
    if (!(row.rpm > 0.0) || !std::isfinite(row.rpm)) Bad(where + "rpm must be > 0");
    if (!std::isfinite(row.dp_evo_pa)) Bad(where + "dp_evo must be a finite pressure");
    for (double v : GainsAsArray(row.gains)) {
      if (!(v >= 0.0) || !std::isfinite(v)) Bad(where + "gains and start velocity must be >= 0");
    }
    AddDistinct(&lifts_m_, row.lift_m);
    AddDistinct(&rpms_, row.rpm);
    AddDistinct(&dp_evos_pa_, row.dp_evo_pa);
  }
  for (std::vector<double>* axis : {&lifts_m_, &rpms_, &dp_evos_pa_}) {
    std::sort(axis->begin(), axis->end());
  }
  const std::size_t n = lifts_m_.size() * rpms_.size() * dp_evos_pa_.size();
  grid_.assign(n, ModelBasedGains{});
  std::vector<bool> seen(n, false);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    const std::size_t k = Index(Position(lifts_m_, rows[r].lift_m), Position(rpms_, rows[r].rpm),
                                Position(dp_evos_pa_, rows[r].dp_evo_pa));
    if (seen[k]) Bad(fmt::format("row {} repeats the node {}", r + 1, Node(rows[r])));
    seen[k] = true;
    grid_[k] = rows[r].gains;
  }
  for (std::size_t il = 0; il < lifts_m_.size(); ++il) {
    for (std::size_t ir = 0; ir < rpms_.size(); ++ir) {
      for (std::size_t id = 0; id < dp_evos_pa_.size(); ++id) {
        if (seen[Index(il, ir, id)]) continue;
        Bad("rows must form a complete lift x rpm x dp_evo grid; missing the node " +
            Node({lifts_m_[il], rpms_[ir], {}, dp_evos_pa_[id]}));
      }
    }
  }
}

std::vector<AdaptiveGainRow> AdaptiveGainTable::DefaultRows() {
  // controllers.md §5: lift, rpm, Kp open, Kp close, Kff open, Kff close, start velocity.
  return {
      {0.017, 820, {130, 95, 0.86, 1.2, 1.2}},  {0.0125, 820, {135, 95, 0.86, 1.15, 0.9}},
      {0.0085, 820, {125, 95, 0.86, 1.1, 0.7}}, {0.017, 400, {130, 95, 0.86, 1.1, 0.4}},
      {0.0125, 400, {135, 95, 0.86, 1.0, 0.4}}, {0.0085, 400, {125, 95, 0.86, 1.0, 0.36}},
  };
}

AdaptiveGainTable AdaptiveGainTable::Default() { return AdaptiveGainTable(DefaultRows()); }

std::vector<AdaptiveGainRow> AdaptiveGainTable::Rows() const {
  std::vector<AdaptiveGainRow> rows;
  for (std::size_t il = 0; il < lifts_m_.size(); ++il) {
    for (std::size_t ir = 0; ir < rpms_.size(); ++ir) {
      for (std::size_t id = 0; id < dp_evos_pa_.size(); ++id) {
        rows.push_back({lifts_m_[il], rpms_[ir], grid_[Index(il, ir, id)], dp_evos_pa_[id]});
      }
    }
  }
  return rows;
}

void AdaptiveGainTable::Lookup(double lift_m, double rpm, double dp_evo_pa,
                               ModelBasedGains* out) const {
  std::size_t i[3];
  double f[3];
  Bracket(lifts_m_, lift_m, &i[0], &f[0]);
  Bracket(rpms_, rpm, &i[1], &f[1]);
  Bracket(dp_evos_pa_, dp_evo_pa, &i[2], &f[2]);
  const std::size_t size[3] = {lifts_m_.size(), rpms_.size(), dp_evos_pa_.size()};
  std::array<double, kScheduledGainCount> sum{};
  for (int corner = 0; corner < 8; ++corner) {
    double w = 1.0;
    std::size_t j[3];
    for (int k = 0; k < 3; ++k) {
      const bool upper = (corner >> k) & 1;
      if (upper && size[k] == 1) {
        w = 0.0;  // a single-value axis has one corner
        break;
      }
      j[k] = i[k] + (upper ? 1 : 0);
      w *= upper ? f[k] : 1.0 - f[k];
    }
    if (w == 0.0) continue;
    const std::array<double, kScheduledGainCount> g = GainsAsArray(grid_[Index(j[0], j[1], j[2])]);
    for (int n = 0; n < kScheduledGainCount; ++n) sum[n] += w * g[n];
  }
  *out = GainsFromArray(sum);
}

std::vector<AdaptiveGainRow> LoadGainSchedule(const ConfigNode& section, std::string_view key) {
  const std::vector<std::vector<double>> rows = section.NumberTable(key, {}, 8);
  std::vector<AdaptiveGainRow> out;
  for (const std::vector<double>& r : rows) {
    out.push_back({r[0] * 1e-3, r[1], {r[3], r[4], r[5], r[6], r[7]}, r[2] * 1e6});
  }
  try {
    AdaptiveGainTable check(out);
  } catch (const InputError& e) {
    section.Fail(key,
                 "rows [lift_mm, rpm, dp_evo_mpa, kp_open, kp_close, kff_open, kff_close, "
                 "start_velocity_m_s] forming a complete lift x rpm x dp_evo grid with lift, "
                 "rpm > 0 and gains >= 0 (" +
                     std::string(e.what()) + ")");
  }
  return out;
}

std::string GainScheduleRowText(const AdaptiveGainRow& r) {
  const ModelBasedGains& g = r.gains;
  return fmt::format("[{:.6g}, {:.6g}, {:.6g}, {:.5g}, {:.5g}, {:.4g}, {:.4g}, {:.4g}]",
                     r.lift_m * 1e3, r.rpm, r.dp_evo_pa * 1e-6, g.kp_open_per_s, g.kp_close_per_s,
                     g.kff_open, g.kff_close, g.start_velocity_m_s);
}

std::string GainScheduleYaml(const std::vector<AdaptiveGainRow>& rows, const std::string& indent) {
  std::string s = indent +
                  "# [lift_mm, rpm, dp_evo_mpa, kp_open, kp_close, kff_open, kff_close, "
                  "start_velocity_m_s]\n";
  for (const AdaptiveGainRow& r : rows) s += indent + "- " + GainScheduleRowText(r) + "\n";
  return s;
}

}  // namespace digihyd
