#include "mbdc/ilc_store.h"

#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "core/config.h"
#include "core/csv.h"

namespace digihyd {

IlcStore::IlcStore(double grid_deg) : grid_deg_(grid_deg) {
  const double n = 720.0 / grid_deg;
  if (!(grid_deg > 0.0) || std::abs(n - std::round(n)) > 1e-9 || n < 8) {
    throw InputError(fmt::format(
        "ILC grid of {} deg: expected a spacing that divides 720 deg into at least 8 points",
        grid_deg));
  }
  points_ = static_cast<int>(std::round(n));
}

void IlcStore::Put(double max_lift_m, double rpm, const std::vector<double>& correction_m) {
  if (static_cast<int>(correction_m.size()) != points_) {
    throw InputError(
        fmt::format("ILC correction of {} points: expected {}", correction_m.size(), points_));
  }
  for (IlcPointCorrection& e : entries_) {
    if (std::abs(e.max_lift_m - max_lift_m) < 1e-6 && std::abs(e.rpm - rpm) < 0.01) {
      e.correction_m = correction_m;
      return;
    }
  }
  entries_.push_back({max_lift_m, rpm, correction_m});
}

std::vector<double> IlcStore::Start(double max_lift_m, double rpm,
                                    const IlcPointCorrection** from) const {
  const IlcPointCorrection* best = nullptr;
  double best_d = std::numeric_limits<double>::infinity();
  for (const IlcPointCorrection& e : entries_) {
    const double dl = (max_lift_m - e.max_lift_m) / 1e-3, dr = (rpm - e.rpm) / 100.0;
    const double d = dl * dl + dr * dr;
    if (d < best_d) {
      best_d = d;
      best = &e;
    }
  }
  if (from != nullptr) *from = best;
  std::vector<double> out(points_, 0.0);
  if (best == nullptr || !(best->max_lift_m > 0.0)) return out;
  const double scale = max_lift_m / best->max_lift_m;
  for (int k = 0; k < points_; ++k) out[k] = best->correction_m[k] * scale;
  return out;
}

void IlcStore::Load(const std::string& path) {
  const CsvTable t = ReadCsvFile(path);
  const auto g = t.metadata.find("grid_deg");
  if (g == t.metadata.end() || std::abs(std::atof(g->second.c_str()) - grid_deg_) > 1e-9) {
    throw InputError(fmt::format("{}: expected the metadata line '# grid_deg = {}' (the ILC grid)",
                                 path, grid_deg_));
  }
  if (static_cast<int>(t.columns.size()) != points_ + 2 || t.columns[0] != "lift_mm" ||
      t.columns[1] != "rpm") {
    throw InputError(fmt::format("{}:{}: expected the header lift_mm,rpm and {} correction columns",
                                 path, t.header_line, points_));
  }
  std::vector<IlcPointCorrection> loaded;
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const std::vector<double>& r = t.rows[i];
    if (!(r[0] > 0.0) || !(r[1] > 0.0)) {
      throw InputError(
          fmt::format("{}:{}: expected lift_mm > 0 and rpm > 0", path, t.LineOfRow(i)));
    }
    IlcPointCorrection e{r[0] * 1e-3, r[1], std::vector<double>(points_)};
    for (int k = 0; k < points_; ++k) {
      if (!std::isfinite(r[k + 2])) {
        throw InputError(fmt::format("{}:{}: column {} ({}): expected a finite correction in mm",
                                     path, t.LineOfRow(i), k + 3, t.columns[k + 2]));
      }
      e.correction_m[k] = r[k + 2] * 1e-3;
    }
    loaded.push_back(std::move(e));
  }
  for (const IlcPointCorrection& e : loaded) Put(e.max_lift_m, e.rpm, e.correction_m);
}

void IlcStore::Save(const std::string& path) const {
  std::vector<std::string> cols = {"lift_mm", "rpm"};
  for (int k = 0; k < points_; ++k) cols.push_back(fmt::format("d{}_mm", k));
  CsvWriter w(path, cols, {fmt::format("grid_deg = {}", grid_deg_)});
  std::vector<double> row(cols.size());
  for (const IlcPointCorrection& e : entries_) {
    row[0] = e.max_lift_m * 1e3;
    row[1] = e.rpm;
    for (int k = 0; k < points_; ++k) row[k + 2] = e.correction_m[k] * 1e3;
    w.WriteRow(row.data());
  }
  w.Close();
}

}  // namespace digihyd
