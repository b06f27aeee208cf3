#include "study/tune.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>
#include <nlopt.hpp>

#include "core/csv.h"
#include "sim/closed_loop.h"
#include "sim/run_config.h"
#include "study/simulation_job.h"
#include "study/study_runner.h"

namespace digihyd {

namespace {

using Gains = std::array<double, kScheduledGainCount>;

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }
double NumOf(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : NAN;
}

// Penalty weights of J (tune.h).
constexpr double kSeatingMarginMPerS = 0.45;
constexpr double kSeatingPenaltyPerMPerS = 20.0;
constexpr double kUnseatedPenalty = 2.0;
constexpr double kDurationMarginS = 14e-3;      // the requirement is 15 ms
constexpr double kDurationPenaltyPerS = 200.0;  // 0.2 per ms beyond the margin
constexpr double kFailedRunPenalty = 100.0;

// The search coordinates of the five gains (tune.h): log-scaled Kp, plain Kff and start
// velocity, within bounds around the start.
struct SearchSpace {
  Gains start{};
  std::array<double, kScheduledGainCount> lower{}, upper{}, step{};
  double kp_scale[2] = {1.0, 1.0};

  explicit SearchSpace(const Gains& g) : start(g) {
    for (int k = 0; k < 2; ++k) {
      kp_scale[k] = g[k] > 0.0 ? g[k] : 100.0;
      lower[k] = std::log(0.25);
      upper[k] = std::log(4.0);
      step[k] = 0.3;
    }
    for (int k = 2; k < 4; ++k) {
      lower[k] = 0.5;
      upper[k] = 1.5;
      step[k] = 0.08;
    }
    lower[4] = 0.0;
    upper[4] = std::max(1.5, 2.0 * g[4]);
    step[4] = 0.15;
  }
  std::vector<double> ToX(const Gains& g) const {
    std::vector<double> x(kScheduledGainCount);
    for (int k = 0; k < 2; ++k) x[k] = g[k] > 0.0 ? std::log(g[k] / kp_scale[k]) : 0.0;
    for (int k = 2; k < kScheduledGainCount; ++k) x[k] = g[k];
    for (int k = 0; k < kScheduledGainCount; ++k) x[k] = std::clamp(x[k], lower[k], upper[k]);
    return x;
  }
  Gains FromX(const std::vector<double>& x) const {
    Gains g{};
    for (int k = 0; k < 2; ++k) g[k] = kp_scale[k] * std::exp(x[k]);
    for (int k = 2; k < kScheduledGainCount; ++k) g[k] = x[k];
    return g;
  }
};

struct Node {
  AdaptiveGainRow start;
  std::vector<OperatingPoint> points;
  std::string id;
  // between_points: the midpoints, judged with `table` (complete, start values; one for every
  // node) whose row `row` is the candidate.
  std::vector<OperatingPoint> between;
  std::shared_ptr<const std::vector<AdaptiveGainRow>> table;
  std::size_t row = 0;

  // The tuning set: the node's points, then the midpoints.
  std::vector<OperatingPoint> AllPoints() const {
    std::vector<OperatingPoint> all = points;
    all.insert(all.end(), between.begin(), between.end());
    return all;
  }
  // The schedule override of a run at `gains`: a constant table, or with midpoints the whole
  // table with the node's row at `gains`.
  ConfigOverride Schedule(const ModelBasedGains& gains) const;
};

std::string NodeId(const AdaptiveGainRow& r) {
  return fmt::format("node lift_mm={},rpm={},dp_evo_mpa={}", r.lift_m * 1e3, r.rpm,
                     r.dp_evo_pa * 1e-6);
}

ConfigOverride Node::Schedule(const ModelBasedGains& gains) const {
  AdaptiveGainRow r = start;
  r.gains = gains;
  if (between.empty()) return ScheduleOverride(r);
  std::vector<AdaptiveGainRow> rows = *table;
  rows[row] = r;
  return ScheduleOverride(rows);
}

// One evaluation of a node's gains: every point of its tuning set.
struct Evaluation {
  double objective = NAN;
  std::vector<TunedPointResult> points;
};

}  // namespace

nlohmann::json TunedPointJson(const TunedPointResult& p) {
  return {{"id", PointId(p.point)},
          {"ran", p.ran},
          {"error", p.error},
          {"start_worst_error_m", Num(p.start_worst_error_m)},
          {"worst_error_m", Num(p.worst_error_m)},
          {"mean_error_m", Num(p.mean_error_m)},
          {"worst_seating_m_s", Num(p.worst_seating_m_s)},
          {"worst_opening_duration_s", Num(p.worst_opening_duration_s)},
          {"worst_closing_duration_s", Num(p.worst_closing_duration_s)},
          {"settled_cycles", p.settled_cycles},
          {"cycles_unseated", p.cycles_unseated},
          {"cycles_passing", p.cycles_passing}};
}

double TuningObjective(const std::vector<TunedPointResult>& points) {
  double worst = 0.0, mean_sum = 0.0, penalty = 0.0;
  for (const TunedPointResult& r : points) {
    if (!r.ran) {
      penalty += kFailedRunPenalty;
      continue;
    }
    worst = std::max(worst, r.worst_error_m * 1e3);
    mean_sum += r.mean_error_m * 1e3;
    const double seat = std::isfinite(r.worst_seating_m_s) ? r.worst_seating_m_s : 1.0;
    penalty += kSeatingPenaltyPerMPerS * std::max(0.0, seat - kSeatingMarginMPerS);
    if (r.settled_cycles > 0) {
      penalty += kUnseatedPenalty * r.cycles_unseated / static_cast<double>(r.settled_cycles);
    }
    // A duration not measured (the valve never got there) counts as far beyond the limit.
    for (const double d : {r.worst_opening_duration_s, r.worst_closing_duration_s}) {
      const double duration = std::isfinite(d) ? d : 2.0 * kDurationMarginS;
      penalty += kDurationPenaltyPerS * std::max(0.0, duration - kDurationMarginS);
    }
  }
  return points.empty() ? 0.0 : worst + mean_sum / static_cast<double>(points.size()) + penalty;
}

namespace {

Evaluation Evaluate(const Node& node, const Gains& gains, const StudyJob& job,
                    const JobContext& context, const TuneOptions& o) {
  SimulationJobOptions sim;
  sim.recorded_cycles = o.settled_cycles;
  sim.metrics = EnvelopeCycleMetrics();
  const ConfigOverride schedule = node.Schedule(GainsFromArray(gains));
  Evaluation ev;
  for (const OperatingPoint& point : node.AllPoints()) {
    StudyJob pj;
    pj.id = PointId(point);
    pj.base = job.base;
    pj.point = point;
    pj.overrides = job.overrides;
    pj.overrides.push_back(schedule);
    pj.cycles = o.cycles;
    std::optional<JobRecord> record;
    try {
      record = JobRecord{pj.id, true, "", RunSimulationJob(pj, context, sim), {}};
    } catch (const RunCancelled&) {
      throw;
    } catch (const std::exception& e) {
      record = JobRecord{pj.id, false, e.what(), {}, {}};
    }
    const EnvelopePoint ep = SummarizeEnvelopePoint(pj, record, o.requirements);
    TunedPointResult r;
    r.point = point;
    r.ran = ep.ran && std::isfinite(ep.worst_max_abs_error_m);
    r.error = ep.ran ? "" : ep.error;
    r.worst_error_m = ep.worst_max_abs_error_m;
    r.mean_error_m = ep.mean_max_abs_error_m;
    r.worst_seating_m_s = ep.worst_seating_velocity_m_s;
    r.worst_opening_duration_s = ep.worst_opening_duration_s;
    r.worst_closing_duration_s = ep.worst_closing_duration_s;
    r.settled_cycles = ep.settled_cycles;
    r.cycles_unseated = ep.cycles_unseated;
    r.cycles_passing = ep.cycles_passing;
    ev.points.push_back(std::move(r));
  }
  ev.objective = TuningObjective(ev.points);
  return ev;
}

// The node's search (tune.h); the job's result.
nlohmann::json TuneNode(const Node& node, const StudyJob& job, const JobContext& context,
                        const TuneOptions& o) {
  const Gains start = GainsAsArray(node.start.gains);
  const SearchSpace space(start);
  const std::vector<double> x0 = space.ToX(start);
  Evaluation start_eval = Evaluate(node, start, job, context, o);
  int evaluations = 1;
  Evaluation best = start_eval;
  Gains best_gains = start;

  struct Search {
    const Node* node;
    const StudyJob* job;
    const JobContext* context;
    const TuneOptions* o;
    const SearchSpace* space;
    const std::vector<double>* x0;
    const Evaluation* start_eval;
    Evaluation* best;
    Gains* best_gains;
    int* evaluations;
    bool cancelled = false;  // RunCancelled inside the callback (NLopt would swallow its type)
  } state{&node, &job, &context, &o, &space, &x0, &start_eval, &best, &best_gains, &evaluations};
  auto objective = [](const std::vector<double>& x, std::vector<double>&, void* data) {
    auto* s = static_cast<Search*>(data);
    if (x == *s->x0) return s->start_eval->objective;  // the start, already run
    if (*s->evaluations >= s->o->budget) throw nlopt::forced_stop();
    const Gains g = s->space->FromX(x);
    Evaluation ev;
    try {
      ev = Evaluate(*s->node, g, *s->job, *s->context, *s->o);
    } catch (const RunCancelled&) {
      s->cancelled = true;
      throw nlopt::forced_stop();
    }
    ++*s->evaluations;
    const double j = ev.objective;
    if (j < s->best->objective) {
      *s->best = std::move(ev);
      *s->best_gains = g;
    }
    return j;
  };
  if (o.budget > 1) {
    nlopt::opt opt(nlopt::LN_SBPLX, kScheduledGainCount);
    opt.set_lower_bounds(std::vector<double>(space.lower.begin(), space.lower.end()));
    opt.set_upper_bounds(std::vector<double>(space.upper.begin(), space.upper.end()));
    opt.set_initial_step(std::vector<double>(space.step.begin(), space.step.end()));
    opt.set_min_objective(objective, &state);
    opt.set_maxeval(o.budget);  // its first call is the start, already run
    opt.set_xtol_abs(1e-3);
    std::vector<double> x = x0;
    double minf = 0.0;
    try {
      opt.optimize(x, minf);
    } catch (const nlopt::forced_stop&) {
      // budget reached (or cancelled, below)
    } catch (const nlopt::roundoff_limited&) {
      // converged as far as it can: keep the best
    }
    if (state.cancelled) throw RunCancelled("tune: node abandoned");
  }
  for (std::size_t i = 0; i < best.points.size(); ++i) {
    best.points[i].start_worst_error_m = start_eval.points[i].worst_error_m;
  }
  nlohmann::json points = nlohmann::json::array();
  for (const TunedPointResult& p : best.points) points.push_back(TunedPointJson(p));
  return {{"start_gains", start},        {"gains", best_gains},
          {"evaluations", evaluations},  {"start_objective", start_eval.objective},
          {"objective", best.objective}, {"points", points}};
}

TunedNode NodeFromRecord(const Node& node, const JobRecord& record) {
  TunedNode t;
  t.start = node.start;
  t.tuned = node.start;
  t.tuned_here = true;
  const nlohmann::json& r = record.result;
  Gains g{};
  for (int k = 0; k < kScheduledGainCount; ++k) g[k] = r.at("gains").at(k).get<double>();
  t.tuned.gains = GainsFromArray(g);
  t.evaluations = r.value("evaluations", 0);
  t.start_objective = NumOf(r, "start_objective");
  t.objective = NumOf(r, "objective");
  const nlohmann::json& pts = r.at("points");
  for (std::size_t i = 0; i < node.points.size() + node.between.size() && i < pts.size(); ++i) {
    const nlohmann::json& p = pts[i];
    TunedPointResult q;
    q.point = i < node.points.size() ? node.points[i] : node.between[i - node.points.size()];
    q.ran = p.value("ran", false);
    q.error = p.value("error", "");
    q.start_worst_error_m = NumOf(p, "start_worst_error_m");
    q.worst_error_m = NumOf(p, "worst_error_m");
    q.mean_error_m = NumOf(p, "mean_error_m");
    q.worst_seating_m_s = NumOf(p, "worst_seating_m_s");
    q.worst_opening_duration_s = NumOf(p, "worst_opening_duration_s");
    q.worst_closing_duration_s = NumOf(p, "worst_closing_duration_s");
    q.settled_cycles = p.value("settled_cycles", 0);
    q.cycles_unseated = p.value("cycles_unseated", 0);
    q.cycles_passing = p.value("cycles_passing", 0);
    (i < node.points.size() ? t.points : t.between).push_back(std::move(q));
  }
  return t;
}

// Inverse-square-distance mean of the tuned nodes' gains, keys scaled by their ranges.
void FillUntunedNodes(std::vector<TunedNode>* nodes) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  auto keys = [](const AdaptiveGainRow& r) {
    return std::array<double, 3>{r.lift_m, r.rpm, r.dp_evo_pa};
  };
  for (const TunedNode& n : *nodes) {
    const auto k = keys(n.tuned);
    for (int i = 0; i < 3; ++i) {
      lo[i] = std::min(lo[i], k[i]);
      hi[i] = std::max(hi[i], k[i]);
    }
  }
  for (TunedNode& n : *nodes) {
    if (n.tuned_here) continue;
    Gains sum{};
    double wsum = 0.0;
    const auto a = keys(n.tuned);
    for (const TunedNode& m : *nodes) {
      if (!m.tuned_here) continue;
      const auto b = keys(m.tuned);
      double d2 = 0.0;
      for (int i = 0; i < 3; ++i) {
        const double range = hi[i] > lo[i] ? hi[i] - lo[i] : 1.0;
        d2 += std::pow((a[i] - b[i]) / range, 2);
      }
      const double w = 1.0 / std::max(d2, 1e-12);
      const Gains g = GainsAsArray(m.tuned.gains);
      for (int k = 0; k < kScheduledGainCount; ++k) sum[k] += w * g[k];
      wsum += w;
    }
    if (wsum > 0.0) {
      for (double& v : sum) v /= wsum;
      n.tuned.gains = GainsFromArray(sum);
    }
  }
}

// The union of a table axis and the grid's values of that key, sorted.
std::vector<double> AxisUnion(std::vector<double> table_axis, const std::vector<double>& grid) {
  for (double v : grid) {
    if (std::find(table_axis.begin(), table_axis.end(), v) == table_axis.end()) {
      table_axis.push_back(v);
    }
  }
  std::sort(table_axis.begin(), table_axis.end());
  return table_axis;
}

// The midpoints of each node with points to its neighbours along every key (tune.h), and the
// complete table they are judged with: the start table read at the union of its nodes and the
// grid's.
void AddBetweenPoints(const AdaptiveGainTable& start_table, const std::vector<double>& lifts_m,
                      const std::vector<double>& rpms, const std::vector<double>& dps_pa,
                      std::vector<Node>* nodes) {
  const std::vector<double> lift = AxisUnion(start_table.lifts_m(), lifts_m);
  const std::vector<double> rpm = AxisUnion(start_table.rpms(), rpms);
  const std::vector<double> dp = AxisUnion(start_table.dp_evos_pa(), dps_pa);
  auto table = std::make_shared<std::vector<AdaptiveGainRow>>();
  for (double l : lift) {
    for (double r : rpm) {
      for (double d : dp) {
        AdaptiveGainRow row;
        row.lift_m = l;
        row.rpm = r;
        row.dp_evo_pa = d;
        start_table.Lookup(l, r, d, &row.gains);
        table->push_back(row);
      }
    }
  }
  for (Node& n : *nodes) {
    if (n.points.empty()) continue;
    n.table = table;
    for (std::size_t i = 0; i < table->size(); ++i) {
      const AdaptiveGainRow& r = (*table)[i];
      if (r.lift_m == n.start.lift_m && r.rpm == n.start.rpm && r.dp_evo_pa == n.start.dp_evo_pa) {
        n.row = i;
      }
    }
    std::vector<double> supplies;
    for (const OperatingPoint& p : n.points) supplies.push_back(p.supply_pressure_mpa);
    std::sort(supplies.begin(), supplies.end());
    OperatingPoint at;
    at.lift_mm = n.start.lift_m * 1e3;
    at.rpm = n.start.rpm;
    at.dp_evo_mpa = n.start.dp_evo_pa * 1e-6;
    at.supply_pressure_mpa = supplies[(supplies.size() - 1) / 2];
    auto add_midpoints = [&](const std::vector<double>& axis, double value, double scale,
                             double OperatingPoint::*field) {
      const auto it = std::find(axis.begin(), axis.end(), value);
      const std::size_t k = static_cast<std::size_t>(it - axis.begin());
      for (const std::size_t j : {k - 1, k + 1}) {
        if (k == axis.size() || j >= axis.size()) continue;  // k - 1 wraps at k = 0
        OperatingPoint p = at;
        p.*field = 0.5 * (value + axis[j]) * scale;
        n.between.push_back(p);
      }
    };
    add_midpoints(lift, n.start.lift_m, 1e3, &OperatingPoint::lift_mm);
    add_midpoints(rpm, n.start.rpm, 1.0, &OperatingPoint::rpm);
    add_midpoints(dp, n.start.dp_evo_pa, 1e-6, &OperatingPoint::dp_evo_mpa);
  }
}

}  // namespace

std::vector<AdaptiveGainRow> StartingSchedule(const ConfigSource& base,
                                              const std::vector<ConfigOverride>& overrides) {
  const RunConfig cfg = ParseRunConfig(base.yaml_text, base.name, overrides);
  if (cfg.controller.kind != ControllerKind::kMbc && cfg.controller.kind != ControllerKind::kMbdc) {
    throw InputError(
        fmt::format("{}: controller.kind is {}: tune fills the gain table of mbc and mbdc (the P "
                    "controller's gain is the 6 dB-margin gain of the linear model)",
                    base.name, ControllerKindName(cfg.controller.kind)));
  }
  return cfg.controller.mbc.gain_rows;
}

std::string WithoutGainTable(const std::string& yaml_text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw InputError(fmt::format("{}: {}", name, e.what()));
  }
  if (root.IsMap() && root["controller"] && root["controller"].IsMap()) {
    YAML::Node c = root["controller"];
    c.remove("schedule");
    if (c["mbc"] && c["mbc"].IsMap()) c["mbc"].remove("table");
  }
  YAML::Emitter out;
  out << root;
  return std::string(out.c_str()) + "\n";
}

ConfigOverride ScheduleOverride(const AdaptiveGainRow& row) {
  return ScheduleOverride(std::vector<AdaptiveGainRow>{row});
}

ConfigOverride ScheduleOverride(const std::vector<AdaptiveGainRow>& rows) {
  std::string text = "[";
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (i > 0) text += ", ";
    text += GainScheduleRowText(rows[i]);
  }
  text += ']';
  return {"controller.schedule", text};
}

TuneResult TuneGains(const std::shared_ptr<const ConfigSource>& base,
                     const std::vector<ConfigOverride>& overrides, const OperatingGrid& grid,
                     const TuneOptions& o) {
  if (o.budget < 1) throw InputError(fmt::format("tune: budget {} must be >= 1", o.budget));
  if (o.cycles < 1 || o.settled_cycles < 1 || o.settled_cycles > o.cycles) {
    throw InputError(
        fmt::format("tune: settled cycles {} must be between 1 and the cycles per run ({})",
                    o.settled_cycles, o.cycles));
  }
  if (grid.points.empty()) throw InputError("tune: the grid has no points");
  const AdaptiveGainTable start_table(StartingSchedule(*base, overrides));
  auto stripped = std::make_shared<ConfigSource>(*base);
  stripped->yaml_text = WithoutGainTable(base->yaml_text, base->name);

  // The table's keys: the distinct lift, rpm and dp_evo of the grid.
  std::vector<double> lifts, rpms, dps;
  for (const OperatingPoint& p : grid.points) {
    for (auto [axis, v] : {std::pair{&lifts, p.lift_mm * 1e-3}, std::pair{&rpms, p.rpm},
                           std::pair{&dps, p.dp_evo_mpa * 1e6}}) {
      if (std::find(axis->begin(), axis->end(), v) == axis->end()) axis->push_back(v);
    }
  }
  for (auto* axis : {&lifts, &rpms, &dps}) std::sort(axis->begin(), axis->end());
  std::vector<Node> nodes;
  for (double l : lifts) {
    for (double r : rpms) {
      for (double d : dps) {
        Node n;
        n.start.lift_m = l;
        n.start.rpm = r;
        n.start.dp_evo_pa = d;
        start_table.Lookup(l, r, d, &n.start.gains);
        n.id = NodeId(n.start);
        for (const OperatingPoint& p : grid.points) {
          if (p.lift_mm * 1e-3 == l && p.rpm == r && p.dp_evo_mpa * 1e6 == d) {
            n.points.push_back(p);
          }
        }
        nodes.push_back(std::move(n));
      }
    }
  }
  if (o.between_points) AddBetweenPoints(start_table, lifts, rpms, dps, &nodes);

  std::vector<StudyJob> jobs;
  std::vector<std::size_t> job_node;
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    if (nodes[i].points.empty()) continue;
    StudyJob job;
    job.id = nodes[i].id;
    job.base = stripped;
    job.overrides = overrides;
    job.cycles = o.cycles;
    for (const OperatingPoint& p : nodes[i].AllPoints()) {
      job.cost_hint += o.budget * SimulationCostHint(o.cycles, p.rpm);
      StudyJob check = job;
      check.point = p;
      check.overrides.push_back(nodes[i].Schedule(nodes[i].start.gains));
      try {
        BuildJobConfig(check);  // every point's configuration is valid before anything runs
      } catch (const InputError& e) {
        throw InputError(fmt::format("point {}: {}", PointLabel(p), e.what()));
      }
    }
    job.origin = nodes[i].id;
    jobs.push_back(std::move(job));
    job_node.push_back(i);
  }
  std::map<std::string, const Node*> by_id;
  for (const Node& n : nodes) by_id[n.id] = &n;
  const JobFunction run = [&by_id, o](const StudyJob& job, const JobContext& context) {
    return TuneNode(*by_id.at(job.id), job, context, o);
  };

  nlohmann::json overrides_json = nlohmann::json::array();
  for (const ConfigOverride& c : overrides) overrides_json.push_back(c.Text());
  StudyOptions so;
  so.threads = o.threads;
  so.resume = o.resume;
  so.results_dir = o.results_dir;
  so.header = {{"command", "tune"},
               {"config", base->name},
               {"config_fingerprint", TextFingerprint(base->yaml_text)},
               {"overrides", overrides_json},
               {"grid", grid.name},
               {"cycles", o.cycles},
               {"settled_cycles", o.settled_cycles},
               {"budget", o.budget},
               {"between_points", o.between_points}};
  so.ranks = o.ranks;
  so.stop = o.stop;
  so.progress = o.progress;
  const StudyOutcome outcome = RunStudy(jobs, run, so);

  TuneResult result;
  result.complete = outcome.Complete() && !outcome.interrupted;
  result.nodes_done_before = outcome.done_before;
  for (const Node& n : nodes) {
    TunedNode t;
    t.start = n.start;
    t.tuned = n.start;
    result.nodes.push_back(std::move(t));
  }
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    const std::optional<JobRecord>& rec = outcome.records[j];
    const Node& n = nodes[job_node[j]];
    if (!rec) continue;
    if (!rec->ok) {
      throw InputError(fmt::format("tune: {} failed: {}", n.id, rec->error));
    }
    result.nodes[job_node[j]] = NodeFromRecord(n, *rec);
  }
  FillUntunedNodes(&result.nodes);
  for (const TunedNode& n : result.nodes) result.schedule.push_back(n.tuned);
  return result;
}

std::string TunedControllerYaml(const ConfigSource& base,
                                const std::vector<AdaptiveGainRow>& schedule,
                                const std::vector<std::string>& comment) {
  YAML::Node root = YAML::Load(WithoutGainTable(base.yaml_text, base.name));
  YAML::Node controller = root.IsMap() && root["controller"] ? YAML::Node(root["controller"])
                                                             : YAML::Node(YAML::NodeType::Map);
  if (controller["mbc"] && controller["mbc"].IsMap() && controller["mbc"].size() == 0) {
    controller.remove("mbc");
  }
  YAML::Node out_root;
  out_root["controller"] = controller;
  YAML::Emitter out;
  out.SetIndent(2);
  out << out_root;
  std::string s;
  for (const std::string& line : comment) s += "# " + line + "\n";
  s += out.c_str();
  s += "\n  schedule:\n" + GainScheduleYaml(schedule, "    ");
  return s;
}

void WriteTuningCsv(const TuneResult& r, const std::string& grid_name,
                    const std::string& config_name, const std::string& path) {
  CsvWriter w(
      path,
      {"lift_mm", "rpm", "dp_evo_mpa", "supply_pressure_mpa", "kp_open_per_s", "kp_close_per_s",
       "kff_open", "kff_close", "start_velocity_m_s", "start_worst_max_error_mm",
       "worst_max_error_mm", "mean_max_error_mm", "worst_seating_velocity_m_s", "cycles_unseated",
       "seated", "evaluations", "run_failed"},
      {fmt::format("config = {}", config_name), fmt::format("grid = {}", grid_name)});
  for (const TunedNode& n : r.nodes) {
    const Gains g = GainsAsArray(n.tuned.gains);
    for (const TunedPointResult& p : n.points) {
      const double row[] = {p.point.lift_mm,
                            p.point.rpm,
                            p.point.dp_evo_mpa,
                            p.point.supply_pressure_mpa,
                            g[0],
                            g[1],
                            g[2],
                            g[3],
                            g[4],
                            p.start_worst_error_m * 1e3,
                            p.worst_error_m * 1e3,
                            p.mean_error_m * 1e3,
                            p.worst_seating_m_s,
                            static_cast<double>(p.cycles_unseated),
                            p.ran && p.cycles_unseated == 0 ? 1.0 : 0.0,
                            static_cast<double>(n.evaluations),
                            p.ran ? 0.0 : 1.0};
      w.WriteRow(row);
    }
  }
  w.Close();
}

}  // namespace digihyd
