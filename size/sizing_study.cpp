#include "size/sizing_study.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>

#include "core/config.h"
#include "core/named_choice.h"
#include "sim/closed_loop.h"
#include "sim/requirements.h"
#include "size/gain_rule.h"
#include "study/simulation_job.h"
#include "study/tune.h"

namespace digihyd {

namespace {

double Get(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return (it != j.end() && it->is_number()) ? it->get<double>() : NAN;
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

void AddDistinct(std::vector<std::string>* v, const std::string& s) {
  if (std::find(v->begin(), v->end(), s) == v->end()) v->push_back(s);
}

// Worst of two errors where NaN means "none yet".
double WorseOf(double a, double b) {
  if (std::isnan(a)) return b;
  if (std::isnan(b)) return a;
  return std::max(a, b);
}

PointScore ScorePoint(const StudyJob& job, const std::string& scenario,
                      const std::optional<JobRecord>& record) {
  PointScore p;
  p.point = job.point.value_or(OperatingPoint{});
  p.scenario = scenario;
  if (!record) {
    p.error = "not run";
    return p;
  }
  if (!record->ok) {
    p.error = record->error;
    return p;
  }
  p.ran = true;
  double energy = 0.0, switches = 0.0;
  for (const nlohmann::json& c : record->result.at("per_cycle")) {
    ++p.settled_cycles;
    const bool met = c.value("met", false);
    p.cycles_met += met ? 1 : 0;
    for (const auto& m : c.at("missed")) AddDistinct(&p.missed, m.get<std::string>());
    const double e = Get(c, "max_abs_tracking_error_m");
    const double e_or_inf = std::isfinite(e) ? e : INFINITY;  // no event window: no tracking
    if (!(e_or_inf <= p.worst_error_m)) {
      p.worst_error_m = e_or_inf;
      p.worst_cycle = c.value("cycle", 0) + 1;
      p.worst_flow_limited = c.value("flow_limited", false);
      p.worst_phase = c.value("peak_phase", "");
      p.worst_crank_deg = Get(c, "peak_crank_deg");
    }
    energy += Get(c, "pump_energy_j");
    switches += Get(c, "switches");
  }
  if (p.settled_cycles > 0) {
    p.mean_pump_energy_j = energy / p.settled_cycles;
    p.mean_switches = switches / p.settled_cycles;
  }
  return p;
}

}  // namespace

FaultSet ParseFaultSet(const std::string& name) {
  return NamedChoice<FaultSet>("--faults", name,
                               {{"none", FaultSet::kNone},
                                {"stuck-closed", FaultSet::kStuckClosed},
                                {"all", FaultSet::kAll}});
}

std::vector<FaultScenario> FaultScenarios(FaultSet set, int supply_valves, int tank_valves) {
  std::vector<FaultScenario> v{{"none", "", 0, ""}};
  if (set == FaultSet::kNone) return v;
  std::vector<std::string> kinds{"stuck_closed"};
  if (set == FaultSet::kAll) kinds.push_back("stuck_open");
  for (const std::string& kind : kinds) {
    const std::string shown = kind == "stuck_closed" ? "stuck closed" : "stuck open";
    for (int i = 1; i <= supply_valves; ++i) {
      v.push_back({fmt::format("P{} {}", i, shown), "supply", i, kind});
    }
    for (int i = 1; i <= tank_valves; ++i) {
      v.push_back({fmt::format("T{} {}", i, shown), "tank", i, kind});
    }
  }
  return v;
}

const char* GainsSourceName(GainsSource s) { return s == GainsSource::kRule ? "rule" : "config"; }

std::vector<ConfigOverride> CandidateScenarioOverrides(const SizingSettings& s,
                                                       const BankCandidate& c,
                                                       const FaultScenario& f) {
  std::vector<ConfigOverride> o = CandidateOverrides(c, s.base_banks);
  if (s.gains == GainsSource::kRule) {
    for (ConfigOverride& g : RuleGainOverrides(GainsFromRule(c))) o.push_back(std::move(g));
  }
  if (!f.edge.empty()) {
    o.push_back({"valves.faults",
                 fmt::format("[{{edge: {}, valve: {}, kind: {}}}]", f.edge, f.valve, f.kind)});
  }
  return o;
}

std::vector<StudyJob> CandidateJobs(const SizingSettings& s, const BankCandidate& c) {
  std::vector<StudyJob> jobs;
  const std::string cid = CandidateId(c);
  // With rule gains the file's own table (controller.schedule or mbc.table) goes: the rule's
  // schedule replaces it.
  const std::shared_ptr<const ConfigSource> base =
      s.gains == GainsSource::kRule
          ? std::make_shared<const ConfigSource>(
                ConfigSource{s.base->name, WithoutGainTable(s.base->yaml_text, s.base->name)})
          : s.base;
  for (const FaultScenario& f : FaultScenarios(s.faults, static_cast<int>(c.supply_lpm.size()),
                                               static_cast<int>(c.tank_lpm.size()))) {
    const std::vector<ConfigOverride> overrides = CandidateScenarioOverrides(s, c, f);
    for (std::size_t i = 0; i < s.grid.points.size(); ++i) {
      StudyJob job;
      job.point = s.grid.points[i];
      job.id = cid + "|fault=" + f.name + "|" + PointId(s.grid.points[i]);
      job.base = base;
      job.overrides = overrides;
      job.cycles = s.cycles;
      job.cost_hint = SimulationCostHint(s.cycles, s.grid.points[i].rpm);
      job.origin = fmt::format("candidate {}, {}, {}", cid, f.name, s.grid.origins[i]);
      jobs.push_back(std::move(job));
    }
  }
  return jobs;
}

JobFunction SizingJobFunction(int settled_cycles) {
  return [settled_cycles](const StudyJob& job, const JobContext& context) {
    const RunConfig config = BuildJobConfig(job);
    RunOptions run;
    run.cycles = job.cycles;
    run.record_trace = false;
    run.cancel = context.abandon;
    const RunResult r = RunClosedLoop(config, run);
    const int n = static_cast<int>(r.cycles.size());
    const int k = std::min(settled_cycles, n);
    nlohmann::json cycles = nlohmann::json::array();
    for (int i = n - k; i < n; ++i) {
      const CycleReport& c = r.cycles[static_cast<std::size_t>(i)];
      const CycleMetrics& m = c.metrics;
      const CycleVerdict v = JudgeCycle(m);
      nlohmann::json missed = nlohmann::json::array();
      for (int q = 0; q < kRequirementCount; ++q) {
        if (v.verdicts[static_cast<std::size_t>(q)] == Verdict::kMissed) {
          missed.push_back(std::string(RequirementName(static_cast<Requirement>(q))));
        }
      }
      std::uint64_t switches = 0;
      for (std::uint64_t s : c.switches_supply) switches += s;
      for (std::uint64_t s : c.switches_tank) switches += s;
      cycles.push_back({{"cycle", m.cycle},
                        {"max_abs_tracking_error_m", Num(m.max_abs_tracking_error_m)},
                        {"met", v.met()},
                        {"missed", missed},
                        {"seating_velocity_m_s", Num(m.seating_velocity_m_s)},
                        {"pump_energy_j", Num(c.energy.balance.pump_j)},
                        {"switches", switches},
                        {"flow_limited", m.peak_error_flow_limited},
                        {"peak_phase", m.peak_error_phase},
                        {"peak_crank_deg", Num(m.peak_error_crank_deg)}});
    }
    return nlohmann::json{{"cycles_run", n}, {"per_cycle", std::move(cycles)}};
  };
}

CandidateScore ScoreCandidate(const SizingSettings& s, const BankCandidate& c,
                              const std::vector<std::optional<JobRecord>>& records) {
  CandidateScore score;
  score.candidate = c;
  score.id = CandidateId(c);
  score.gains = s.gains;
  const std::vector<StudyJob> jobs = CandidateJobs(s, c);
  const std::vector<FaultScenario> scenarios = FaultScenarios(
      s.faults, static_cast<int>(c.supply_lpm.size()), static_cast<int>(c.tank_lpm.size()));
  const std::size_t n = s.grid.points.size();
  score.complete = records.size() == jobs.size();
  double energy = 0.0, switches = 0.0;
  int ran = 0;
  for (std::size_t j = 0; j < jobs.size() && j < records.size(); ++j) {
    score.complete = score.complete && records[j].has_value();
    const FaultScenario& f = scenarios[j / n];
    PointScore p = ScorePoint(jobs[j], f.name, records[j]);
    if (f.edge.empty()) {
      ++score.points_total;
      score.points_meeting += p.Meets() ? 1 : 0;
      score.worst_case_error_m = WorseOf(score.worst_case_error_m, p.WorstErrorOrInf());
      if (p.ran) {
        energy += p.mean_pump_energy_j;
        switches += p.mean_switches;
        ++ran;
      }
      score.nominal.push_back(std::move(p));
    } else {
      ++score.fault_points_total;
      score.fault_points_meeting += p.Meets() ? 1 : 0;
      score.fault_worst_case_error_m = WorseOf(score.fault_worst_case_error_m, p.WorstErrorOrInf());
      score.faulted.push_back(std::move(p));
    }
  }
  if (ran > 0) {
    score.pump_energy_j = energy / ran;
    score.switches_per_cycle = switches / ran;
  }
  return score;
}

bool RanksBefore(const CandidateScore& a, const CandidateScore& b) {
  // NaN (nothing judged) ranks last: compare as +inf.
  auto key = [](double v) { return std::isnan(v) ? INFINITY : v; };
  if (key(a.worst_case_error_m) != key(b.worst_case_error_m)) {
    return key(a.worst_case_error_m) < key(b.worst_case_error_m);
  }
  if (a.points_meeting != b.points_meeting) return a.points_meeting > b.points_meeting;
  if (key(a.fault_worst_case_error_m) != key(b.fault_worst_case_error_m)) {
    return key(a.fault_worst_case_error_m) < key(b.fault_worst_case_error_m);
  }
  if (key(a.pump_energy_j) != key(b.pump_energy_j)) {
    return key(a.pump_energy_j) < key(b.pump_energy_j);
  }
  const double fa = a.installed_supply_lpm() + a.installed_tank_lpm();
  const double fb = b.installed_supply_lpm() + b.installed_tank_lpm();
  if (fa != fb) return fa < fb;
  return a.id < b.id;
}

SizingEvaluator::SizingEvaluator(SizingSettings settings, StudyOptions options)
    : settings_(std::move(settings)), options_(std::move(options)) {}

std::vector<CandidateScore> SizingEvaluator::Evaluate(const std::vector<BankCandidate>& candidates,
                                                      const std::string& origin) {
  std::vector<BankCandidate> fresh;
  for (const BankCandidate& c : candidates) {
    const bool known = std::any_of(scored_.begin(), scored_.end(),
                                   [&](const CandidateScore& s) { return s.candidate == c; }) ||
                       std::find(fresh.begin(), fresh.end(), c) != fresh.end();
    if (!known) fresh.push_back(c);
  }
  if (!fresh.empty() && !interrupted_) {
    std::vector<StudyJob> jobs;
    std::vector<std::size_t> first_job;
    for (const BankCandidate& c : fresh) {
      first_job.push_back(jobs.size());
      for (StudyJob& j : CandidateJobs(settings_, c)) jobs.push_back(std::move(j));
    }
    StudyOptions o = options_;
    o.resume = first_batch_ ? options_.resume : true;
    o.progress.label = fmt::format(
        "{} [candidate {}{}]", options_.progress.label, scored_.size() + 1,
        fresh.size() > 1 ? fmt::format("-{}", scored_.size() + fresh.size()) : std::string());
    first_batch_ = false;
    const StudyOutcome outcome = RunStudy(jobs, SizingJobFunction(settings_.settled_cycles), o);
    jobs_done_before_ += outcome.done_before;
    interrupted_ = outcome.interrupted || !outcome.Complete();
    for (std::size_t k = 0; k < fresh.size(); ++k) {
      const std::size_t end = k + 1 < fresh.size() ? first_job[k + 1] : jobs.size();
      const std::vector<std::optional<JobRecord>> records(
          outcome.records.begin() + static_cast<std::ptrdiff_t>(first_job[k]),
          outcome.records.begin() + static_cast<std::ptrdiff_t>(end));
      CandidateScore score = ScoreCandidate(settings_, fresh[k], records);
      score.origin = origin;
      if (score.complete) scored_.push_back(std::move(score));
    }
  }
  std::vector<CandidateScore> out;
  for (const BankCandidate& c : candidates) {
    const auto it = std::find_if(scored_.begin(), scored_.end(),
                                 [&](const CandidateScore& s) { return s.candidate == c; });
    if (it != scored_.end()) {
      out.push_back(*it);
    } else {
      CandidateScore missing;
      missing.candidate = c;
      missing.id = CandidateId(c);
      missing.origin = origin;
      out.push_back(std::move(missing));
    }
  }
  return out;
}

}  // namespace digihyd
