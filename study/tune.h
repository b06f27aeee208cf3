#pragma once
// Filling the adaptive gain table (mbdc/gain_schedule.h) by closed-loop search (issue 7 §2):
// the library behind `digihyd tune`, callable by other studies (size tunes each candidate).
//
// The table's nodes are the distinct (lift, rpm, dp_evo) of the grid's points; the points at a
// node (e.g. the three supply pressures of the default grid) are its tuning set. Per node, a
// derivative-free search (NLopt, Sbplx: a subspace Nelder-Mead that handles bounds) over the
// five scheduled gains x = (Kp open, Kp close, Kff open, Kff close, start velocity), each run
// with those gains as a constant table, minimises
//
//   J(x) = max_points worst_e + mean_points mean_e                        [mm]
//        + 20 * max(0, v_seat - 0.45 m/s) / (m/s)                         seating (< 0.5 m/s)
//        + 2 * (share of settled cycles not seated between events)         seated
//        + 0.2 * max(0, t_open - 14 ms) / ms + the same for t_close        durations (<= 15 ms)
//        + 100 per point whose run failed
//
// with worst_e / mean_e the worst and mean max |e| over EVERY settled cycle (the last K of the
// run; a limit cycle among them counts, the last cycle alone does not). Kp is searched on a log
// scale within [1/4, 4] x its starting value, Kff in [0.5, 1.5], the start velocity in
// [0, max(1.5, 2 x start)] m/s. The start is the configuration's own table read at the node;
// the search keeps the best point it evaluated, so J never ends above the start's. A node of the
// table without grid points (a grid that is not a full lift x rpm x dp_evo product) gets the
// inverse-square-distance mean of the tuned nodes (keys scaled by their ranges): reported as
// filled, not tuned.
//
// With between_points, each node is also judged between the nodes: at the midpoints to its
// neighbouring table nodes along each key (lift, rpm, dp_evo; the neighbours of the union of
// the configuration's table and the grid), at the median supply pressure of its points, run
// with the whole table in which the node's row is the candidate and every other row its start
// value. Tuned to its own points alone, a node's gains fit exactly those operating points: with
// the shipped 3+3 table, 450 and 550 rpm met +-0.5 mm at 6 and 9 of 27 points against 26 of 27
// at the 400 rpm node. The midpoints enter J like the node's points; nodes are still tuned in
// parallel against their neighbours' start values (a Jacobi pass: repeat from the result).
//
// Each node is one study job (study_runner.h): nodes run in parallel, a finished node is kept in
// the results folder, and an interrupted tuning resumes with the nodes it had not finished.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mbdc/gain_schedule.h"
#include "sim/requirements.h"
#include "study/envelope.h"
#include "study/interrupt.h"
#include "study/operating_grid.h"
#include "study/progress.h"
#include "study/rank_group.h"
#include "study/study_job.h"

namespace digihyd {

struct TuneOptions {
  int cycles = 16;              // per closed-loop evaluation
  int settled_cycles = 8;       // the last K of them are judged
  int budget = 40;              // closed-loop evaluations (of all the node's points) per node
  int threads = 0;              // 0: one per core
  bool resume = false;          // keep the finished nodes in results_dir
  bool between_points = false;  // also judge each node at the midpoints to its neighbours
  std::string results_dir;      // required: the study's resumable results
  RankGroup* ranks = nullptr;
  StopRequest* stop = nullptr;
  ProgressOptions progress;
  Requirements requirements;
};

// One point of a node's tuning set at the node's tuned gains.
struct TunedPointResult {
  OperatingPoint point;
  bool ran = false;
  std::string error;
  double start_worst_error_m = NAN;  // at the starting gains
  double worst_error_m = NAN, mean_error_m = NAN;
  double worst_seating_m_s = NAN;
  double worst_opening_duration_s = NAN, worst_closing_duration_s = NAN;  // 2-98 %, settled
  int settled_cycles = 0, cycles_unseated = 0, cycles_passing = 0;
};

// J of a node's evaluated points (the formula above).
double TuningObjective(const std::vector<TunedPointResult>& points);

// The point as a tuning job stores it (NaN as null).
nlohmann::json TunedPointJson(const TunedPointResult& p);

struct TunedNode {
  AdaptiveGainRow start;    // keys and starting gains
  AdaptiveGainRow tuned;    // keys and tuned (or filled) gains
  bool tuned_here = false;  // false: no grid point at this node, gains filled from neighbours
  int evaluations = 0;
  double start_objective = NAN, objective = NAN;
  std::vector<TunedPointResult> points;
  std::vector<TunedPointResult> between;  // the midpoints (between_points), at the tuned gains
};

struct TuneResult {
  std::vector<TunedNode> nodes;           // lift-major, then rpm, then dp_evo
  std::vector<AdaptiveGainRow> schedule;  // the complete tuned table
  bool complete = false;                  // every node tuned (false: interrupted)
  int nodes_done_before = 0;              // found finished in results_dir (resume)
};

// The configuration's own table, as the tuner starts from (controller.schedule or mbc.table;
// defaults when neither). Throws InputError for a configuration whose controller is not mbc or
// mbdc (the P controller has no scheduled table) and for any error of the file.
std::vector<AdaptiveGainRow> StartingSchedule(const ConfigSource& base,
                                              const std::vector<ConfigOverride>& overrides);

// The base text without controller.schedule and controller.mbc.table, so that a job's override
// `controller.schedule=[[...]]` sets the table alone. Throws InputError for unreadable YAML.
std::string WithoutGainTable(const std::string& yaml_text, const std::string& name);

// The override that sets a constant table of one row.
ConfigOverride ScheduleOverride(const AdaptiveGainRow& row);
// The override that sets the whole table.
ConfigOverride ScheduleOverride(const std::vector<AdaptiveGainRow>& rows);

// Tunes every node of the grid's table. Throws InputError for bad options or configuration
// (before anything runs), and what RunStudy throws. An interrupted run returns complete = false.
TuneResult TuneGains(const std::shared_ptr<const ConfigSource>& base,
                     const std::vector<ConfigOverride>& overrides, const OperatingGrid& grid,
                     const TuneOptions& options);

// The `controller` section of the base configuration with the tuned table in place of its own
// (as controller.schedule), preceded by `comment` lines ("# " added): drops into the config.
std::string TunedControllerYaml(const ConfigSource& base,
                                const std::vector<AdaptiveGainRow>& schedule,
                                const std::vector<std::string>& comment);

// tuning.csv: one row per grid point: lift_mm, rpm, dp_evo_mpa, supply_pressure_mpa, the five
// tuned gains, start_worst_max_error_mm, worst_max_error_mm, mean_max_error_mm,
// worst_seating_velocity_m_s, cycles_unseated, seated, evaluations, run_failed.
void WriteTuningCsv(const TuneResult& result, const std::string& grid_name,
                    const std::string& config_name, const std::string& path);

}  // namespace digihyd
