#pragma once
// The envelope evaluation (issue 7 §3): one configuration at every point of an operating grid,
// each point judged on EVERY settled cycle (the last K of the run), not the last one only.
//
// Per point, over the settled cycles: the worst and mean max |tracking error|, the worst and
// mean rms error, the worst seating velocity, the longest opening and closing durations, the
// closed phase (seated between events or not, largest lift off the seat), and where the worst
// cycle's peak lies (crank angle, phase, and whether every valve of the active edge was open
// there: flow-limited, or not: controller-limited). Each cycle is judged by sim/requirements.h's
// JudgeCycle, the one judge simulate, compare, tune and size use: a point meets the envelope
// when no settled cycle misses a requirement (tracking, seating velocity, seated, opening and
// closing durations where the profile asks for them).

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/cycle_metrics.h"
#include "sim/requirements.h"
#include "study/result_store.h"
#include "study/simulation_job.h"
#include "study/study_job.h"

namespace digihyd {

// The per-cycle metrics an envelope job records (SimulationJobOptions::metrics).
std::vector<std::string> EnvelopeCycleMetrics();

// The metrics JudgeCycle looks at, read back from one recorded cycle (an entry of
// RunSimulationJob's "per_cycle"; null is NaN, a missing "seated" is a closed phase not judged).
CycleMetrics RecordedCycleMetrics(const nlohmann::json& cycle);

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
  int cycles_judged_seated = 0;            // settled cycles whose closed phase was judged
  int cycles_unseated = 0;                 // of those, the valve left its seat
  double worst_closed_phase_lift_m = NAN;  // largest lift in a judged closed phase
  // Every distinct missed requirement over the settled cycles (RequirementName, in
  // Requirement order).
  std::vector<std::string> misses;
  bool WithinTracking() const { return ran && cycles_within_tracking == settled_cycles; }
  bool Pass() const { return ran && settled_cycles > 0 && cycles_passing == settled_cycles; }
  bool Seated() const { return ran && cycles_unseated == 0; }
  std::string Cause() const;  // "flow-limited" | "controller-limited" | "failed: ..."
};

// `record` is the job's stored record (none: the job did not finish).
EnvelopePoint SummarizeEnvelopePoint(const StudyJob& job, const std::optional<JobRecord>& record,
                                     const Requirements& req);

struct EnvelopeReport {
  std::string config, grid;
  int cycles = 0, settled_cycles = 0;
  Requirements requirements;
  std::vector<EnvelopePoint> points;
  int CountWithinTracking() const;
  int CountPassing() const;
  int CountFailedRuns() const;
  int CountSeated() const;
  // Index of the point with the largest worst max |e| (a failed run counts as worst of all);
  // -1 when there are no points.
  int WorstErrorPoint() const;
  int WorstSeatingPoint() const;  // -1 when no point seated
};

// envelope.csv: one row per point, numeric columns only (0/1 for yes/no), readable by
// core/csv.h: lift_mm, rpm, dp_evo_mpa, supply_pressure_mpa, settled_cycles, cycles_passing,
// worst_max_abs_error_mm, mean_max_abs_error_mm, worst_cycle, worst_rms_error_mm,
// mean_rms_error_mm, worst_seating_velocity_m_s, worst_opening_duration_ms,
// worst_closing_duration_ms, worst_peak_crank_deg, worst_peak_flow_limited, cycles_unseated,
// worst_closed_phase_lift_mm, within_0p5_mm, seated, pass, run_failed.
void WriteEnvelopeCsv(const EnvelopeReport& report, const std::string& path);
nlohmann::json EnvelopeJson(const EnvelopeReport& report);
// The console table: one row per point, then the share within +-0.5 mm, the share meeting
// every requirement, the worst point and its cause, the worst seating, and seated everywhere.
std::string EnvelopeTable(const EnvelopeReport& report);

}  // namespace digihyd
