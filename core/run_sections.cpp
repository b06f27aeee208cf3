#include "core/run_sections.h"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/csv.h"
#include "core/units.h"

namespace digihyd {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// A table file named in the YAML, relative to the YAML file's folder.
std::string ResolveNextTo(const ConfigNode& section, const std::string& file) {
  const std::filesystem::path p(file);
  if (p.is_absolute()) return file;
  const std::filesystem::path yaml(section.File());
  if (!yaml.has_parent_path()) return file;
  return (yaml.parent_path() / p).string();
}

// Two columns of a CSV table, the second in `primary_unit` or (fallback) `secondary_unit`
// scaled by `secondary_to_primary`. Any NaN is an error: a table needs every value.
void ReadTwoColumnFile(const ConfigNode& section, const std::string& path,
                       const std::string& x_column, const std::string& primary,
                       const std::string& secondary, double secondary_to_primary,
                       std::vector<double>* x, std::vector<double>* y) {
  const CsvTable t = ReadCsvFile(path);
  const int ix = t.ColumnIndex(x_column);
  int iy = t.ColumnIndex(primary);
  double scale = 1.0;
  if (iy < 0) {
    iy = t.ColumnIndex(secondary);
    scale = secondary_to_primary;
  }
  if (ix < 0 || iy < 0) {
    section.Fail("table_file", fmt::format("a CSV file with columns {} and {} (or {}); '{}' has "
                                           "none of them",
                                           x_column, primary, secondary, path));
  }
  if (t.rows.empty()) section.Fail("table_file", fmt::format("a CSV file with rows ('{}')", path));
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const double xv = t.rows[r][static_cast<std::size_t>(ix)];
    const double yv = t.rows[r][static_cast<std::size_t>(iy)];
    if (std::isnan(xv) || std::isnan(yv)) {
      throw InputError(fmt::format("{}:{}: empty or nan value in a table (every value is needed)",
                                   path, t.LineOfRow(r)));
    }
    x->push_back(xv);
    y->push_back(yv * scale);
  }
}

}  // namespace

EngineConfig LoadEngineSection(const ConfigNode& s) {
  EngineConfig c;
  EngineGeometry& g = c.geometry;
  c.rpm = s.Number("rpm", c.rpm, {0.0, 3000.0, true});
  g.bore_m = s.Number("bore_m", g.bore_m, Range::Positive());
  g.stroke_m = s.Number("stroke_m", g.stroke_m, Range::Positive());
  g.rod_length_m = s.Number("rod_length_m", g.rod_length_m, Range::Positive());
  g.valve_clearance_at_tdc_m = units::Mm(s.Number(
      "valve_clearance_at_tdc_mm", units::ToMm(g.valve_clearance_at_tdc_m), Range::NonNegative()));
  g.safety_zone_m =
      units::Mm(s.Number("safety_zone_mm", units::ToMm(g.safety_zone_m), Range::NonNegative()));
  if (!(g.rod_length_m > 0.5 * g.stroke_m)) {
    s.Fail("rod_length_m", fmt::format("a connecting rod longer than the crank radius "
                                       "(stroke_m / 2 = {} m)",
                                       0.5 * g.stroke_m));
  }
  return c;
}

LiftProfile LoadProfileSection(const ConfigNode& s) {
  const std::string kind = s.Choice("kind", "polynomial", {"polynomial", "table"});
  // Every key is read whatever the kind, so that none is reported as unknown.
  PolynomialProfileParams p;
  p.open_start_deg = s.Number("open_start_deg", p.open_start_deg);
  p.open_end_deg = s.Number("open_end_deg", p.open_end_deg);
  p.close_start_deg = s.Number("close_start_deg", p.close_start_deg);
  p.close_end_deg = s.Number("close_end_deg", p.close_end_deg);
  p.max_lift_m = units::Mm(s.Number("max_lift_mm", units::ToMm(p.max_lift_m), Range::Positive()));
  const std::vector<double> theta = s.NumberList("theta_deg", {});
  const std::vector<double> lift_mm = s.NumberList("lift_mm", {}, Range::NonNegative());
  const std::string file = s.String("table_file", "");
  const std::string interp =
      s.Choice("interpolation", "monotone_cubic", {"linear", "monotone_cubic"});

  if (kind == "polynomial") {
    if (!(p.open_end_deg > p.open_start_deg)) {
      s.Fail("open_end_deg",
             fmt::format("an angle after open_start_deg ({} deg)", p.open_start_deg));
    }
    if (!(p.close_start_deg >= p.open_end_deg)) {
      s.Fail("close_start_deg",
             fmt::format("an angle at or after open_end_deg ({} deg)", p.open_end_deg));
    }
    if (!(p.close_end_deg > p.close_start_deg)) {
      s.Fail("close_end_deg",
             fmt::format("an angle after close_start_deg ({} deg)", p.close_start_deg));
    }
    if (!(p.close_end_deg - p.open_start_deg < kDegPerCycle)) {
      s.Fail("close_end_deg", fmt::format("an angle less than 720 deg after open_start_deg ({} "
                                          "deg)",
                                          p.open_start_deg));
    }
    return LiftProfile::Polynomial(p);
  }

  // kind: table
  std::vector<double> th, lift_m;
  const std::string where = file.empty() ? "theta_deg" : "table_file";
  try {
    if (!file.empty()) {
      if (!theta.empty() || !lift_mm.empty()) {
        s.Fail("table_file", "either table_file or theta_deg/lift_mm, not both");
      }
      const std::string path = ResolveNextTo(s, file);
      ReadTwoColumnFile(s, path, "theta_deg", "lift_mm", "lift_m", 1e3, &th, &lift_m);
      for (double& v : lift_m) v = units::Mm(v);
    } else {
      if (theta.empty() || lift_mm.empty()) {
        s.Fail("kind", "'table' with theta_deg: [...] and lift_mm: [...] (or table_file)");
      }
      if (theta.size() != lift_mm.size()) {
        s.Fail("lift_mm", fmt::format("as many lifts as theta_deg has angles ({}), got {}",
                                      theta.size(), lift_mm.size()));
      }
      th = theta;
      for (double v : lift_mm) lift_m.push_back(units::Mm(v));
    }
    return LiftProfile::Table(
        std::move(th), std::move(lift_m),
        interp == "linear" ? TableInterpolation::kLinear : TableInterpolation::kMonotoneCubic);
  } catch (const ConfigError&) {
    throw;
  } catch (const InputError& e) {
    s.Fail(where, fmt::format("a valid lift table ({})", e.what()));
  }
}

CylinderPressureTable LoadLoadSection(const ConfigNode& s, const EngineGeometry& geometry,
                                      double default_evo_deg) {
  const std::string kind =
      s.Choice("kind", "generated", {"generated", "table", "constant", "none"});
  GeneratedCylinderPressureParams g;
  g.evo_deg = default_evo_deg;
  g.dp_evo_pa = units::MPa(s.Number("dp_evo_mpa", units::ToMPa(g.dp_evo_pa), {-10.0, 10.0}));
  g.port_pressure_pa = units::MPa(
      s.Number("port_pressure_mpa", units::ToMPa(g.port_pressure_pa), {0.0, 10.0, true}));
  g.evo_deg = s.Number("evo_deg", g.evo_deg);
  g.polytropic_exponent = s.Number("polytropic_exponent", g.polytropic_exponent, {1.0, 2.0});
  g.decay_constant_deg = s.Number("decay_constant_deg", g.decay_constant_deg, {0.0, 360.0, true});
  g.peak_deg = s.Number("peak_deg", g.peak_deg, {0.0, 720.0});
  g.compression_ratio = s.Number("compression_ratio", g.compression_ratio, {1.0, kInf, true});
  g.table_step_deg = s.Number("table_step_deg", g.table_step_deg, {0.0, 10.0, true});
  g.combustion_duration_deg =
      s.Number("combustion_duration_deg", g.combustion_duration_deg, {0.0, 360.0, true});
  g.compression_start_deg = s.Number("compression_start_deg", g.compression_start_deg);
  const std::vector<double> theta = s.NumberList("theta_deg", {}, {0.0, kDegPerCycle});
  const std::vector<double> p_cyl_mpa = s.NumberList("p_cyl_mpa", {}, Range::Positive());
  const std::string file = s.String("table_file", "");
  const double dp_mpa = s.Number("dp_mpa", 0.0, {-10.0, 10.0});

  try {
    if (kind == "none") return CylinderPressureTable::NoLoad(g.port_pressure_pa);
    if (kind == "constant") {
      if (!(g.port_pressure_pa + units::MPa(dp_mpa) > 0.0)) {
        s.Fail("dp_mpa", fmt::format("a differential above -port_pressure_mpa (-{} MPa), so that "
                                     "the cylinder pressure stays > 0",
                                     units::ToMPa(g.port_pressure_pa)));
      }
      return CylinderPressureTable::ConstantDifferential(units::MPa(dp_mpa), g.port_pressure_pa);
    }
    if (kind == "generated") {
      if (!(g.port_pressure_pa + g.dp_evo_pa > 0.0)) {
        s.Fail("dp_evo_mpa", fmt::format("a differential above -port_pressure_mpa (-{} MPa), so "
                                         "that the cylinder pressure stays > 0",
                                         units::ToMPa(g.port_pressure_pa)));
      }
      const double a_evo = WrapCrankAngleDeg(g.evo_deg - g.peak_deg);
      const double a_cs = WrapCrankAngleDeg(g.compression_start_deg - g.peak_deg);
      if (!(a_evo > 0.0 && a_evo < a_cs)) {
        s.Fail("evo_deg", fmt::format("an opening angle after peak_deg ({} deg) and before "
                                      "compression_start_deg ({} deg) in the cycle",
                                      g.peak_deg, g.compression_start_deg));
      }
      return CylinderPressureTable::Generate(g, geometry);
    }
    // kind: table
    std::vector<double> th, p_pa;
    if (!file.empty()) {
      if (!theta.empty() || !p_cyl_mpa.empty()) {
        s.Fail("table_file", "either table_file or theta_deg/p_cyl_mpa, not both");
      }
      try {
        ReadTwoColumnFile(s, ResolveNextTo(s, file), "theta_deg", "p_cyl_mpa", "p_cyl_pa", 1e-6,
                          &th, &p_pa);
      } catch (const ConfigError&) {
        throw;
      } catch (const InputError& e) {
        s.Fail("table_file", fmt::format("a readable pressure table ({})", e.what()));
      }
      for (double& v : p_pa) v = units::MPa(v);
    } else {
      if (theta.empty() || p_cyl_mpa.empty()) {
        s.Fail("kind", "'table' with theta_deg: [...] and p_cyl_mpa: [...] (or table_file)");
      }
      if (theta.size() != p_cyl_mpa.size()) {
        s.Fail("p_cyl_mpa", fmt::format("as many pressures as theta_deg has angles ({}), got {}",
                                        theta.size(), p_cyl_mpa.size()));
      }
      th = theta;
      for (double v : p_cyl_mpa) p_pa.push_back(units::MPa(v));
    }
    return CylinderPressureTable(std::move(th), std::move(p_pa), g.port_pressure_pa);
  } catch (const ConfigError&) {
    throw;
  } catch (const InputError& e) {
    // A consistency error between several keys: name the section.
    throw ConfigError(s.File(), s.Line(), s.Path(), e.what());
  }
}

}  // namespace digihyd
