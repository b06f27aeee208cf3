#pragma once
// The sizing evaluation (valve-banks.md §3, issue 9): a candidate bank judged over an operating
// grid, nominally and with one valve stuck at a time, each (candidate, scenario, point) one
// study job (study/study_runner.h) appended to the results file as it finishes, so a resumed
// study skips every finished job.
//
//   job id   "P=2.5,5,10;T=4.5,9,18|fault=P1 stuck closed|lift_mm=17,rpm=900,..."
//   job      the base configuration + the point + the candidate's banks (bank_candidate.h)
//            + the controller gains of the rule (gain_rule.h; or the base's own) + the fault
//   result   {"per_cycle": [{"cycle", "max_abs_tracking_error_m", "met", "missed",
//             "seating_velocity_m_s", "pump_energy_j", "switches", "flow_limited",
//             "peak_phase", "peak_crank_deg"}, ...]}  for the last `settled` cycles, each judged
//            with sim/requirements.h JudgeCycle (tracking, seating velocity, seated, durations)
//
// A point meets the requirements when every settled cycle does. Per candidate:
//
//   worst_case_error_m        max over the nominal points of the worst settled max |e| (a run
//                             that failed, e.g. diverged, counts as +inf)
//   points_meeting / total    nominal points meeting every requirement
//   fault_worst_case_error_m  the same over every fault scenario (NaN without faults)
//   fault_points_meeting      (scenario, point) pairs meeting, of fault_points_total
//   pump_energy_j             mean pump energy per settled cycle over the nominal points
//   switches_per_cycle        mean valve switches per settled cycle (both edges), nominal
//
// Ranking (best first): lower worst_case_error_m, then more points meeting, then lower
// fault_worst_case_error_m, lower pump energy, lower installed flow, then the id.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "size/bank_candidate.h"
#include "study/operating_grid.h"
#include "study/result_store.h"
#include "study/study_job.h"
#include "study/study_runner.h"
#include "valvebank/bank_config.h"

namespace digihyd {

enum class FaultSet { kNone, kStuckClosed, kAll };
// "none", "stuck-closed", "all"; throws InputError for anything else.
FaultSet ParseFaultSet(const std::string& name);

struct FaultScenario {
  std::string name;  // "none", "P1 stuck closed", "T3 stuck open"
  std::string edge;  // "" (none), "supply", "tank"
  int valve = 0;     // 1-based
  std::string kind;  // stuck_closed | stuck_open
};
// The nominal scenario first, then one valve stuck at a time: each supply valve, then each tank
// valve, closed (and with kAll then open).
std::vector<FaultScenario> FaultScenarios(FaultSet set, int supply_valves, int tank_valves);

enum class GainsSource { kRule, kConfig };
const char* GainsSourceName(GainsSource s);  // "rule", "config"

struct SizingSettings {
  std::shared_ptr<const ConfigSource> base;
  ValveBanksConfig base_banks;  // the base's banks (valve timing for the candidates)
  OperatingGrid grid;
  FaultSet faults = FaultSet::kNone;
  int cycles = 12;
  int settled_cycles = 5;
  GainsSource gains = GainsSource::kRule;
};

// The overrides of one candidate under one scenario (banks, gains, fault), without the point.
std::vector<ConfigOverride> CandidateScenarioOverrides(const SizingSettings& s,
                                                       const BankCandidate& c,
                                                       const FaultScenario& f);

// Every job of one candidate: scenarios x points, in that order.
std::vector<StudyJob> CandidateJobs(const SizingSettings& s, const BankCandidate& c);

// Runs one job: the simulation, the last `settled_cycles` judged (see above).
JobFunction SizingJobFunction(int settled_cycles);

struct PointScore {
  OperatingPoint point;
  std::string scenario;
  bool ran = false;
  std::string error;  // when not
  int settled_cycles = 0, cycles_met = 0;
  double worst_error_m = NAN;
  int worst_cycle = 0;  // from 1
  bool worst_flow_limited = false;
  std::string worst_phase;
  double worst_crank_deg = NAN;
  std::vector<std::string> missed;  // distinct requirement names missed on any settled cycle
  double mean_pump_energy_j = NAN;
  double mean_switches = NAN;
  bool Meets() const { return ran && settled_cycles > 0 && cycles_met == settled_cycles; }
  // +inf for a run that failed.
  double WorstErrorOrInf() const { return ran ? worst_error_m : INFINITY; }
};

struct CandidateScore {
  BankCandidate candidate;
  std::string id;
  std::string origin;  // "exhaustive", "optimizer", "rounded", "evaluate"
  GainsSource gains = GainsSource::kRule;
  bool complete = false;  // every job has a record
  double worst_case_error_m = NAN;
  int points_meeting = 0, points_total = 0;
  double fault_worst_case_error_m = NAN;
  int fault_points_meeting = 0, fault_points_total = 0;
  double pump_energy_j = NAN;
  double switches_per_cycle = NAN;
  std::vector<PointScore> nominal;  // in grid order
  std::vector<PointScore> faulted;  // scenario by scenario, in grid order
  double installed_supply_lpm() const { return InstalledFlowLpm(candidate.supply_lpm); }
  double installed_tank_lpm() const { return InstalledFlowLpm(candidate.tank_lpm); }
};

// `records` belongs to CandidateJobs(s, c), in the same order.
CandidateScore ScoreCandidate(const SizingSettings& s, const BankCandidate& c,
                              const std::vector<std::optional<JobRecord>>& records);

// Strict weak order of the ranking (see above).
bool RanksBefore(const CandidateScore& a, const CandidateScore& b);

// Runs the jobs of candidates through the study engine, one RunStudy per batch, all batches into
// the same results folder (so a resumed study finds the jobs of every batch it ran before), and
// remembers every candidate scored. The first batch resumes when options.resume is set; later
// ones always do (their results are this study's).
class SizingEvaluator {
 public:
  SizingEvaluator(SizingSettings settings, StudyOptions options);
  // Scores of `candidates` (those scored before come from memory). Throws what RunStudy throws.
  // Sets interrupted() and returns incomplete scores when the study was stopped.
  std::vector<CandidateScore> Evaluate(const std::vector<BankCandidate>& candidates,
                                       const std::string& origin);
  const std::vector<CandidateScore>& scored() const { return scored_; }
  bool interrupted() const { return interrupted_; }
  int jobs_done_before() const { return jobs_done_before_; }
  const SizingSettings& settings() const { return settings_; }

 private:
  SizingSettings settings_;
  StudyOptions options_;
  std::vector<CandidateScore> scored_;
  bool first_batch_ = true;
  bool interrupted_ = false;
  int jobs_done_before_ = 0;
};

}  // namespace digihyd
