#include "calibration/fit_residual_model.h"

#include <algorithm>

#include "core/units.h"

namespace digihyd::fit {

ModelConstants MakeConstants(const FitModel& m) {
  ModelConstants c;
  c.area_m2 = m.area_a_m2;
  c.p_min_pa = m.vapour_pressure_pa;
  c.use_line = m.model_actuator_line;
  if (c.use_line) {
    OilParams oil;
    oil.density_kg_m3 = m.oil_density_kg_m3;
    oil.viscosity_pa_s = m.oil_viscosity_pa_s;
    c.line = PipeConstants::From(m.actuator_line, oil);
  }
  c.supply_count = static_cast<int>(m.supply_valves.size());
  c.valve_count = c.supply_count + static_cast<int>(m.tank_valves.size());
  for (int v = 0; v < c.valve_count; ++v) {
    const FitValveInitial& iv = v < c.supply_count
                                    ? m.supply_valves[static_cast<std::size_t>(v)]
                                    : m.tank_valves[static_cast<std::size_t>(v - c.supply_count)];
    c.k_per_lpm.push_back(units::kM3sPerLpm / std::sqrt(iv.rating_dp_pa));
    c.smooth_ramp.push_back(iv.smooth_ramp);
    c.leakage.push_back(iv.leakage_m3s_per_pa);
    (v < c.supply_count ? c.leak_supply_closed : c.leak_tank_closed) += iv.leakage_m3s_per_pa;
  }
  return c;
}

std::string ValveName(const ModelConstants& mc, int v) {
  return mc.IsSupply(v) ? "p" + std::to_string(v + 1)
                        : "t" + std::to_string(v - mc.supply_count + 1);
}

std::vector<Segment> MakeSegments(const std::vector<PreparedLog>& logs, std::size_t length,
                                  std::size_t min_length, double settle_s, bool per_log_bulk) {
  std::vector<Segment> segments;
  for (std::size_t li = 0; li < logs.size(); ++li) {
    const PreparedLog& log = logs[li];
    const std::size_t n = log.t.size();
    std::size_t i = 0;
    while (i < n) {
      while (i < n && !log.usable[i]) ++i;
      std::size_t j = i;
      while (j < n && log.usable[j]) ++j;
      // [i, j) usable run
      std::size_t a = i;
      while (a < j) {
        std::size_t b = std::min(j, a + length);
        if (j - b < min_length) b = j;  // do not leave a runt
        if (b - a >= min_length) {
          Segment s;
          s.log = &log;
          s.log_index = static_cast<int>(li);
          s.begin = a;
          s.end = b;
          s.tracks = TracksFor(log, log.t[a], log.t[b - 1], settle_s);
          s.bulk_index = per_log_bulk ? li : 0;
          segments.push_back(std::move(s));
        }
        a = b;
      }
      i = j;
    }
  }
  return segments;
}

void AssignSubsteps(const ModelConstants& mc, const FitModel& model, const ParameterStore& store,
                    const FitOptions& o, std::vector<Segment>* windows) {
  // Substeps from the stiffness of the chamber, lambda = |d(dp_A/dt)/dp_A|
  //   = B/V * (K_s g'(p_S - p_A) + K_t g'(p_A - p_T)),
  // with the edge conductances replayed at the stage-1 estimates, both with a margin for
  // what the refinement may still change, so that lambda*h <= max_stiffness_step.
  const double margin = 1.25;
  const double dpt = store.dpt * kPaPerSolverDpt;
  for (Segment& s : *windows) {
    const PreparedLog& log = *s.log;
    const double bulk_hi = margin * store.bulk[s.bulk_index] * kPaPerSolverBulk;
    std::array<ValveResponseReplay<double>, kMaxValves> replay;
    for (std::size_t j = 0; j < s.tracks.size(); ++j) {
      const ValveTrack& tr = s.tracks[j];
      const auto& tb = store.timing[static_cast<std::size_t>(tr.valve)];
      ValveTimes<double> times{tb[0] * kSPerSolverTime, tb[1] * kSPerSolverTime,
                               tb[2] * kSPerSolverTime, tb[3] * kSPerSolverTime};
      replay[j].Start(tr.edges, tr.count, tr.initially_open, times,
                      mc.smooth_ramp[static_cast<std::size_t>(tr.valve)]);
    }
    auto lambda_at = [&](std::size_t i, double t) {
      double k_s = 0.0, k_t = 0.0;
      for (std::size_t j = 0; j < s.tracks.size(); ++j) {
        const int v = s.tracks[j].valve;
        const double k = margin * store.rating[static_cast<std::size_t>(v)][0] *
                         mc.k_per_lpm[static_cast<std::size_t>(v)] * replay[j].At(t);
        (mc.IsSupply(v) ? k_s : k_t) += k;
      }
      const double volume =
          ChamberVolume(model.dead_volume_a_m3, model.area_a_m2, std::max(log.y2[i], 0.0));
      const double g_s = OrificeGDerivative(log.ps2[i] - log.pa2[i], dpt);
      const double g_t = OrificeGDerivative(log.pa2[i] - log.pt2[i], dpt);
      const double lambda = bulk_hi / volume * (k_s * g_s + k_t * g_t);
      return std::isfinite(lambda) ? lambda : 0.0;
    };
    s.substeps.assign(s.end - s.begin - 1, 1);
    double lambda_prev = lambda_at(s.begin, log.t[s.begin]);
    for (std::size_t i = s.begin; i + 1 < s.end; ++i) {
      const double lambda_next = lambda_at(i + 1, log.t[i + 1]);
      const double h = log.t[i + 1] - log.t[i];
      const double n = std::ceil(std::max(lambda_prev, lambda_next) * h / o.max_stiffness_step);
      s.substeps[i - s.begin] =
          static_cast<std::uint8_t>(std::clamp(static_cast<int>(n), 1, o.max_substeps));
      lambda_prev = lambda_next;
    }
    s.p_a0 = std::isfinite(log.pa2[s.begin]) ? log.pa2[s.begin] : log.pa_meas[s.begin];
  }
}

}  // namespace digihyd::fit
