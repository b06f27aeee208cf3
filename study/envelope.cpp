#include "study/envelope.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "core/csv.h"

namespace digihyd {

namespace {

double Get(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return (it != j.end() && it->is_number()) ? it->get<double>() : NAN;
}

void AddMiss(std::vector<std::string>* misses, const std::string& kind) {
  if (std::find(misses->begin(), misses->end(), kind) == misses->end()) misses->push_back(kind);
}

std::string Mm(double m) { return std::isfinite(m) ? fmt::format("{:.3f}", m * 1e3) : "-"; }
std::string Ms(double s) { return std::isfinite(s) ? fmt::format("{:.1f}", s * 1e3) : "-"; }
std::string Mps(double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : "-"; }

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

}  // namespace

std::vector<std::string> EnvelopeCycleMetrics() {
  return {"max_abs_tracking_error_m",
          "rms_tracking_error_m",
          "peak_error",
          "seating_velocity_m_s",
          "opening_duration_s",
          "closing_duration_s",
          "target_opening_duration_s",
          "target_closing_duration_s",
          "seated",
          "closed_phase"};
}

CycleMetrics RecordedCycleMetrics(const nlohmann::json& cycle) {
  CycleMetrics m;
  m.cycle = cycle.value("cycle", 0);
  m.max_abs_tracking_error_m = Get(cycle, "max_abs_tracking_error_m");
  m.rms_tracking_error_m = Get(cycle, "rms_tracking_error_m");
  m.seating_velocity_m_s = Get(cycle, "seating_velocity_m_s");
  m.opening_duration_s = Get(cycle, "opening_duration_s");
  m.closing_duration_s = Get(cycle, "closing_duration_s");
  m.target_opening_duration_s = Get(cycle, "target_opening_duration_s");
  m.target_closing_duration_s = Get(cycle, "target_closing_duration_s");
  if (const auto pe = cycle.find("peak_error"); pe != cycle.end() && pe->is_object()) {
    m.peak_error_crank_deg = Get(*pe, "crank_deg");
    m.peak_error_phase = pe->value("phase", "");
    m.peak_error_flow_limited = pe->value("flow_limited", false);
  }
  const auto seated = cycle.find("seated");
  if (seated != cycle.end() && seated->is_boolean()) {
    ClosedPhaseMetrics& cp = m.closed_phase;
    cp.judged = true;
    if (const auto c = cycle.find("closed_phase"); c != cycle.end() && c->is_object()) {
      cp.complete = c->value("complete", false);
      cp.duration_s = Get(*c, "duration_s");
      cp.unseated_fraction = Get(*c, "unseated_fraction");
      cp.max_valve_lift_m = Get(*c, "max_valve_lift_m");
    }
    // seated() asks for no time off the seat; the record keeps the fraction.
    const double frac = std::isfinite(cp.unseated_fraction) ? cp.unseated_fraction : 1.0;
    const double duration = std::isfinite(cp.duration_s) ? cp.duration_s : 0.0;
    cp.unseated_s = seated->get<bool>() ? 0.0 : std::max(frac * duration, 1e-12);
  }
  return m;
}

std::string EnvelopePoint::Cause() const {
  if (!ran) return "failed: " + error;
  return worst_peak_flow_limited ? "flow-limited" : "controller-limited";
}

EnvelopePoint SummarizeEnvelopePoint(const StudyJob& job, const std::optional<JobRecord>& record,
                                     const Requirements& req) {
  EnvelopePoint p;
  p.point = job.point.value_or(OperatingPoint{});
  p.id = job.id;
  p.origin = job.origin;
  if (!record) {
    p.error = "not run";
    return p;
  }
  if (!record->ok) {
    p.error = record->error;
    return p;
  }
  p.ran = true;
  const nlohmann::json& cycles = record->result.at("per_cycle");
  double sum_e = 0.0, sum_rms = 0.0;
  int n_e = 0, n_rms = 0;
  for (const nlohmann::json& c : cycles) {
    ++p.settled_cycles;
    const CycleMetrics m = RecordedCycleMetrics(c);
    const CycleVerdict verdict = JudgeCycle(m, req);
    p.cycles_passing += verdict.met() ? 1 : 0;
    for (int r = 0; r < kRequirementCount; ++r) {
      if (verdict.verdicts[r] == Verdict::kMissed) {
        AddMiss(&p.misses, std::string(RequirementName(static_cast<Requirement>(r))));
      }
    }
    if (m.closed_phase.judged) {
      ++p.cycles_judged_seated;
      p.cycles_unseated += m.closed_phase.seated() ? 0 : 1;
      const double lift = m.closed_phase.max_valve_lift_m;
      if (std::isfinite(lift) && !(lift <= p.worst_closed_phase_lift_m)) {
        p.worst_closed_phase_lift_m = lift;
      }
    }
    const int cycle = m.cycle + 1;  // reported from 1, as in "cycles 11..20"
    const double e = m.max_abs_tracking_error_m;
    if (std::isfinite(e)) {
      sum_e += e;
      ++n_e;
      p.cycles_within_tracking += e <= req.max_tracking_error_m ? 1 : 0;
      if (!(e <= p.worst_max_abs_error_m)) {  // also replaces the initial NaN
        p.worst_max_abs_error_m = e;
        p.worst_cycle = cycle;
        p.worst_peak_crank_deg = m.peak_error_crank_deg;
        p.worst_peak_phase = m.peak_error_phase;
        p.worst_peak_flow_limited = m.peak_error_flow_limited;
      }
    }
    const double rms = Get(c, "rms_tracking_error_m");
    if (std::isfinite(rms)) {
      sum_rms += rms;
      ++n_rms;
      p.worst_rms_error_m =
          std::isfinite(p.worst_rms_error_m) ? std::max(p.worst_rms_error_m, rms) : rms;
    }
    const double seat = std::abs(m.seating_velocity_m_s);
    if (std::isfinite(seat) && !(seat <= p.worst_seating_velocity_m_s)) {
      p.worst_seating_velocity_m_s = seat;
      p.worst_seating_cycle = cycle;
    }
    for (const auto& [key, worst] :
         {std::pair{"opening_duration_s", &p.worst_opening_duration_s},
          std::pair{"closing_duration_s", &p.worst_closing_duration_s}}) {
      const double d = Get(c, key);
      if (std::isfinite(d) && !(d <= *worst)) *worst = d;
    }
  }
  if (n_e > 0) p.mean_max_abs_error_m = sum_e / n_e;
  if (n_rms > 0) p.mean_rms_error_m = sum_rms / n_rms;
  return p;
}

int EnvelopeReport::CountWithinTracking() const {
  return static_cast<int>(std::count_if(points.begin(), points.end(),
                                        [](const EnvelopePoint& p) { return p.WithinTracking(); }));
}

int EnvelopeReport::CountPassing() const {
  return static_cast<int>(
      std::count_if(points.begin(), points.end(), [](const EnvelopePoint& p) { return p.Pass(); }));
}

int EnvelopeReport::CountFailedRuns() const {
  return static_cast<int>(
      std::count_if(points.begin(), points.end(), [](const EnvelopePoint& p) { return !p.ran; }));
}

int EnvelopeReport::CountSeated() const {
  return static_cast<int>(std::count_if(points.begin(), points.end(),
                                        [](const EnvelopePoint& p) { return p.Seated(); }));
}

int EnvelopeReport::WorstErrorPoint() const {
  int worst = -1;
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    const EnvelopePoint& p = points[static_cast<std::size_t>(i)];
    if (!p.ran) return i;
    if (worst < 0 ||
        p.worst_max_abs_error_m > points[static_cast<std::size_t>(worst)].worst_max_abs_error_m) {
      worst = i;
    }
  }
  return worst;
}

int EnvelopeReport::WorstSeatingPoint() const {
  int worst = -1;
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    const double v = points[static_cast<std::size_t>(i)].worst_seating_velocity_m_s;
    if (std::isfinite(v) &&
        (worst < 0 || v > points[static_cast<std::size_t>(worst)].worst_seating_velocity_m_s)) {
      worst = i;
    }
  }
  return worst;
}

void WriteEnvelopeCsv(const EnvelopeReport& r, const std::string& path) {
  CsvWriter w(
      path,
      {"lift_mm",
       "rpm",
       "dp_evo_mpa",
       "supply_pressure_mpa",
       "settled_cycles",
       "cycles_passing",
       "worst_max_abs_error_mm",
       "mean_max_abs_error_mm",
       "worst_cycle",
       "worst_rms_error_mm",
       "mean_rms_error_mm",
       "worst_seating_velocity_m_s",
       "worst_opening_duration_ms",
       "worst_closing_duration_ms",
       "worst_peak_crank_deg",
       "worst_peak_flow_limited",
       "cycles_unseated",
       "worst_closed_phase_lift_mm",
       "within_0p5_mm",
       "seated",
       "pass",
       "run_failed"},
      {fmt::format("config = {}", r.config), fmt::format("grid = {}", r.grid),
       fmt::format("cycles = {}", r.cycles), fmt::format("settled_cycles = {}", r.settled_cycles)});
  for (const EnvelopePoint& p : r.points) {
    const double row[] = {p.point.lift_mm,
                          p.point.rpm,
                          p.point.dp_evo_mpa,
                          p.point.supply_pressure_mpa,
                          static_cast<double>(p.settled_cycles),
                          static_cast<double>(p.cycles_passing),
                          p.worst_max_abs_error_m * 1e3,
                          p.mean_max_abs_error_m * 1e3,
                          p.ran ? static_cast<double>(p.worst_cycle) : NAN,
                          p.worst_rms_error_m * 1e3,
                          p.mean_rms_error_m * 1e3,
                          p.worst_seating_velocity_m_s,
                          p.worst_opening_duration_s * 1e3,
                          p.worst_closing_duration_s * 1e3,
                          p.worst_peak_crank_deg,
                          p.ran ? (p.worst_peak_flow_limited ? 1.0 : 0.0) : NAN,
                          p.ran ? static_cast<double>(p.cycles_unseated) : NAN,
                          p.worst_closed_phase_lift_m * 1e3,
                          p.WithinTracking() ? 1.0 : 0.0,
                          p.Seated() ? 1.0 : 0.0,
                          p.Pass() ? 1.0 : 0.0,
                          p.ran ? 0.0 : 1.0};
    w.WriteRow(row);
  }
  w.Close();
}

nlohmann::json EnvelopeJson(const EnvelopeReport& r) {
  nlohmann::json points = nlohmann::json::array();
  for (const EnvelopePoint& p : r.points) {
    nlohmann::json j;
    j["id"] = p.id;
    j["point"] = {{"lift_mm", p.point.lift_mm},
                  {"rpm", p.point.rpm},
                  {"dp_evo_mpa", p.point.dp_evo_mpa},
                  {"supply_pressure_mpa", p.point.supply_pressure_mpa}};
    j["ran"] = p.ran;
    if (!p.ran) j["error"] = p.error;
    j["settled_cycles"] = p.settled_cycles;
    j["cycles_passing"] = p.cycles_passing;
    j["cycles_within_tracking"] = p.cycles_within_tracking;
    j["max_abs_tracking_error_m"] = {{"worst", Num(p.worst_max_abs_error_m)},
                                     {"mean", Num(p.mean_max_abs_error_m)},
                                     {"worst_cycle", p.worst_cycle}};
    j["rms_tracking_error_m"] = {{"worst", Num(p.worst_rms_error_m)},
                                 {"mean", Num(p.mean_rms_error_m)}};
    j["seating_velocity_m_s"] = {{"worst", Num(p.worst_seating_velocity_m_s)},
                                 {"worst_cycle", p.worst_seating_cycle}};
    j["opening_duration_s"] = {{"worst", Num(p.worst_opening_duration_s)}};
    j["closing_duration_s"] = {{"worst", Num(p.worst_closing_duration_s)}};
    j["worst_peak"] = {{"crank_deg", Num(p.worst_peak_crank_deg)},
                       {"phase", p.worst_peak_phase},
                       {"flow_limited", p.worst_peak_flow_limited}};
    j["closed_phase"] = {{"cycles_judged", p.cycles_judged_seated},
                         {"cycles_unseated", p.cycles_unseated},
                         {"worst_max_valve_lift_m", Num(p.worst_closed_phase_lift_m)}};
    j["seated"] = p.Seated();
    j["cause"] = p.ran ? p.Cause() : "failed";
    j["misses"] = p.misses;
    j["within_tracking"] = p.WithinTracking();
    j["pass"] = p.Pass();
    points.push_back(std::move(j));
  }
  const int n = static_cast<int>(r.points.size());
  nlohmann::json summary = {{"points", n},
                            {"within_tracking", r.CountWithinTracking()},
                            {"passing", r.CountPassing()},
                            {"seated", r.CountSeated()},
                            {"failed_runs", r.CountFailedRuns()}};
  if (const int w = r.WorstErrorPoint(); w >= 0) summary["worst_error_point"] = r.points[w].id;
  if (const int w = r.WorstSeatingPoint(); w >= 0) summary["worst_seating_point"] = r.points[w].id;
  return {{"config", r.config},
          {"grid", r.grid},
          {"cycles", r.cycles},
          {"settled_cycles", r.settled_cycles},
          {"requirements",
           {{"max_abs_tracking_error_m", r.requirements.max_tracking_error_m},
            {"max_seating_velocity_m_s", r.requirements.max_seating_velocity_m_s},
            {"max_duration_s", r.requirements.max_duration_s}}},
          {"summary", summary},
          {"points", points}};
}

std::string EnvelopeTable(const EnvelopeReport& r) {
  std::string s;
  s += fmt::format("{:<40} {:>15} {:>8} {:>9} {:>13} {:>14}  {:<18} {}\n", "point",
                   "max|e| worst/mean", "rms [mm]", "seat[m/s]", "open/close ms", "peak [deg]",
                   "limited by", "settled cycles passing");
  for (const EnvelopePoint& p : r.points) {
    const std::string label = PointLabel(p.point);
    if (!p.ran) {
      s += fmt::format("{:<40} run failed: {}\n", label, p.error);
      continue;
    }
    std::string verdict = fmt::format("{}/{}", p.cycles_passing, p.settled_cycles);
    if (!p.misses.empty()) {
      std::string kinds;
      for (const std::string& m : p.misses) kinds += (kinds.empty() ? "" : ", ") + m;
      verdict += " (" + kinds + ")";
    }
    s += fmt::format("{:<40} {:>7}/{:<7} {:>8} {:>9} {:>6}/{:<6} {:>4.0f} {:<9}  {:<18} {}\n",
                     label, Mm(p.worst_max_abs_error_m), Mm(p.mean_max_abs_error_m),
                     Mm(p.worst_rms_error_m), Mps(p.worst_seating_velocity_m_s),
                     Ms(p.worst_opening_duration_s), Ms(p.worst_closing_duration_s),
                     p.worst_peak_crank_deg, p.worst_peak_phase, p.Cause(), verdict);
  }
  const int n = static_cast<int>(r.points.size());
  auto share = [&](int k) { return n > 0 ? 100.0 * k / n : 0.0; };
  s += fmt::format("\nsettled cycles {}..{} of {} judged at each point\n",
                   r.cycles - r.settled_cycles + 1, r.cycles, r.cycles);
  s += fmt::format("within +-{:.1f} mm on every settled cycle: {} of {} points ({:.0f} %)\n",
                   r.requirements.max_tracking_error_m * 1e3, r.CountWithinTracking(), n,
                   share(r.CountWithinTracking()));
  s += fmt::format("meeting every requirement on every settled cycle: {} of {} points ({:.0f} %)\n",
                   r.CountPassing(), n, share(r.CountPassing()));
  if (const int w = r.WorstErrorPoint(); w >= 0) {
    const EnvelopePoint& p = r.points[static_cast<std::size_t>(w)];
    if (p.ran) {
      s += fmt::format("worst point: {}: {} mm in cycle {} at {:.0f} deg CA ({}), {}\n",
                       PointLabel(p.point), Mm(p.worst_max_abs_error_m), p.worst_cycle,
                       p.worst_peak_crank_deg, p.worst_peak_phase, p.Cause());
    } else {
      s += fmt::format("worst point: {}: {}\n", PointLabel(p.point), p.Cause());
    }
  }
  if (const int w = r.WorstSeatingPoint(); w >= 0) {
    const EnvelopePoint& p = r.points[static_cast<std::size_t>(w)];
    s += fmt::format("worst seating: {}: {} m/s in cycle {}\n", PointLabel(p.point),
                     Mps(p.worst_seating_velocity_m_s), p.worst_seating_cycle);
  }
  s += fmt::format("seated between events on every settled cycle: {} of {} points{}\n",
                   r.CountSeated(), n, r.CountSeated() == n ? " (everywhere)" : "");
  if (const int f = r.CountFailedRuns(); f > 0) s += fmt::format("failed runs: {}\n", f);
  return s;
}

}  // namespace digihyd
