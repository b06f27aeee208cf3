#pragma once
// The envelope evaluation (issue 7 §3): one configuration at every point of an operating grid,
// each point judged on EVERY settled cycle (the last K of the run), not the last one only.
//
// Per point, over the settled cycles: the worst and mean max |tracking error|, the worst and
// mean rms error, the worst seating velocity, the longest opening and closing durations, and
// where the worst cycle's peak lies (crank angle, phase, and whether every valve of the active
// edge was open there: flow-limited, or not: controller-limited). A point meets the envelope
// when every settled cycle meets the requirements (ehva-model.md §8, valve-banks.md §3):
//
//   max |e| over the event window <= 0.5 mm
//   seating velocity              <  0.5 m/s   (and the valve seats)
//   opening and closing durations <= 15 ms     where the profile asks for that, i.e. where the
//                                              target's own 2-98 % duration is <= 15 ms (at
//                                              900 rpm: 10.8 ms); slower profiles (400 rpm:
//                                              24 ms) are followed within the tracking bound
//   and the lift crosses 2 % and 98 % on both flanks.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/result_store.h"
#include "study/simulation_job.h"
#include "study/study_job.h"

namespace digihyd {

struct EnvelopeRequirements {
  double max_abs_tracking_error_m = 0.5e-3;
  double max_seating_velocity_m_s = 0.5;  // must stay below
  double max_duration_s = 15e-3;          // opening and closing each, where the target's is less
};

// The per-cycle metrics an envelope job records (SimulationJobOptions::metrics).
std::vector<std::string> EnvelopeCycleMetrics();

struct EnvelopeCycleVerdict {
  bool pass = true;
  std::vector<std::string> misses;   // kinds: "max |e|", "seating", "opening", "closing"
  std::vector<std::string> details;  // per miss: "max |e| 0.620 mm", "closing 17.1 ms", ...
};

// One recorded cycle (an entry of RunSimulationJob's "per_cycle") against the requirements. A
// metric that is missing (null: the lift never reached the level, the valve never seated)
// is a miss.
EnvelopeCycleVerdict JudgeCycleAgainstRequirements(const nlohmann::json& cycle,
                                                   const EnvelopeRequirements& req);

struct EnvelopePoint {
  OperatingPoint point;
  std::string id, origin;
  bool ran = false;   // the job finished without an error
  std::string error;  // when it did not
  int settled_cycles = 0;
  int cycles_passing = 0;
  int cycles_within_tracking = 0;  // max |e| within the bound
  int worst_cycle = 0;             // of the worst max |e|; cycles counted from 1
  double worst_max_abs_error_m = NAN, mean_max_abs_error_m = NAN;
  double worst_rms_error_m = NAN, mean_rms_error_m = NAN;
  double worst_seating_velocity_m_s = NAN;
  int worst_seating_cycle = 0;
  double worst_opening_duration_s = NAN, worst_closing_duration_s = NAN;
  double worst_peak_crank_deg = NAN;
  std::string worst_peak_phase;
  bool worst_peak_flow_limited = false;
  std::vector<std::string> misses;  // every distinct kind of miss over the settled cycles
  bool WithinTracking() const { return ran && cycles_within_tracking == settled_cycles; }
  bool Pass() const { return ran && settled_cycles > 0 && cycles_passing == settled_cycles; }
  std::string Cause() const;  // "flow-limited" | "controller-limited" | "failed: ..."
};

// `record` is the job's stored record (none: the job did not finish).
EnvelopePoint SummarizeEnvelopePoint(const StudyJob& job, const std::optional<JobRecord>& record,
                                     const EnvelopeRequirements& req);

struct EnvelopeReport {
  std::string config, grid;
  int cycles = 0, settled_cycles = 0;
  EnvelopeRequirements requirements;
  std::vector<EnvelopePoint> points;
  int CountWithinTracking() const;
  int CountPassing() const;
  int CountFailedRuns() const;
  // Index of the point with the largest worst max |e| (a failed run counts as worst of all);
  // -1 when there are no points.
  int WorstErrorPoint() const;
  int WorstSeatingPoint() const;  // -1 when no point seated
};

// envelope.csv: one row per point, numeric columns only (0/1 for yes/no), readable by
// core/csv.h: lift_mm, rpm, dp_evo_mpa, supply_pressure_mpa, settled_cycles, cycles_passing,
// worst_max_abs_error_mm, mean_max_abs_error_mm, worst_cycle, worst_rms_error_mm,
// mean_rms_error_mm, worst_seating_velocity_m_s, worst_opening_duration_ms,
// worst_closing_duration_ms, worst_peak_crank_deg, worst_peak_flow_limited, within_0p5_mm,
// pass, run_failed.
void WriteEnvelopeCsv(const EnvelopeReport& report, const std::string& path);
nlohmann::json EnvelopeJson(const EnvelopeReport& report);
// The console table: one row per point, then the share within +-0.5 mm, the share meeting
// every requirement, the worst point and its cause, and the worst seating.
std::string EnvelopeTable(const EnvelopeReport& report);

}  // namespace digihyd
