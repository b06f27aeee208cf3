#pragma once
// The study engine: runs a list of jobs on every core of this process (a pool of std::thread
// workers taking the next job from one atomic counter), and under `mpirun -n K` across ranks
// (rank_group.h: each rank takes its share). Each finished job is appended at once to the
// results folder (result_store.h), so a resumed study skips what is done and an interrupted
// one loses only the jobs in flight. A job that throws is recorded as failed with its message.
//
// The records come back in job-list order whatever the thread and rank counts and whether the
// study was resumed; each is read back from the results folder, so a resumed study returns
// exactly what an uninterrupted one does (apart from wall_s).
//
// Order of work: by decreasing StudyJob::cost_hint (longest first), so the last jobs to finish
// are short ones and the cores idle little at the end.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "study/interrupt.h"
#include "study/progress.h"
#include "study/rank_group.h"
#include "study/result_store.h"
#include "study/study_job.h"

namespace digihyd {

struct StudyOptions {
  int threads = 0;      // worker threads in this process; 0: one per core
  bool resume = false;  // keep the results in results_dir and skip their jobs
  std::string results_dir;
  nlohmann::json header;        // what the study is; a resumed study must match (result_store.h)
  RankGroup* ranks = nullptr;   // nullptr: this process alone
  StopRequest* stop = nullptr;  // Ctrl-C (interrupt.h); nullptr: runs to the end
  ProgressOptions progress;     // shown by rank 0 only, for its share of the jobs
};

struct StudyOutcome {
  std::vector<std::optional<JobRecord>> records;  // per job, in list order; empty: not done
  int done_before = 0;  // jobs of the list found finished when the study started
  int finished_now = 0, failed_now = 0, abandoned_now = 0;  // this process, this session
  bool interrupted = false;                                 // on any rank
  int Finished() const;                                     // records present
  int Failed() const;                                       // records with status failed
  bool Complete() const { return Finished() == static_cast<int>(records.size()); }
};

// Throws InputError for repeated job ids, for results already in results_dir when not
// resuming, and for stored results that are malformed or of another study (nothing is run
// then). A write error of the results file stops the study and is rethrown.
StudyOutcome RunStudy(const std::vector<StudyJob>& jobs, const JobFunction& run,
                      const StudyOptions& options);

// Where a study command keeps its finished jobs while it runs: the output folder's sibling
// "DIR.partial" (absolute).
std::string StudyPartialDir(const std::string& out_dir);
// The command line that resumes an interrupted study: `command_line` with " --resume".
std::string ResumeCommand(const std::string& command_line);
// Writes a whole text file. Throws InputError when it cannot.
void WriteTextFile(const std::string& path, const std::string& text);

// Worker threads for a request: `requested` when > 0, else one per core (at least 1).
int ResolveThreadCount(int requested);

// The stored record of a finished job (result_store.h).
nlohmann::json MakeJobRecord(const StudyJob& job, bool ok, const nlohmann::json& result,
                             const std::string& error, double wall_s);

}  // namespace digihyd
