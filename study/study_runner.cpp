#include "study/study_runner.h"

#include <chrono>
#include <condition_variable>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <thread>
#include <unordered_map>

#include <fmt/format.h>

#include "core/config.h"

namespace digihyd {

int StudyOutcome::Finished() const {
  int n = 0;
  for (const auto& r : records) n += r.has_value() ? 1 : 0;
  return n;
}

int StudyOutcome::Failed() const {
  int n = 0;
  for (const auto& r : records) n += (r.has_value() && !r->ok) ? 1 : 0;
  return n;
}

int ResolveThreadCount(int requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw > 0 ? static_cast<int>(hw) : 1;
}

nlohmann::json MakeJobRecord(const StudyJob& job, bool ok, const nlohmann::json& result,
                             const std::string& error, double wall_s) {
  nlohmann::json j;
  j["id"] = job.id;
  j["status"] = ok ? "ok" : "failed";
  if (job.point) {
    j["point"] = {{"lift_mm", job.point->lift_mm},
                  {"rpm", job.point->rpm},
                  {"dp_evo_mpa", job.point->dp_evo_mpa},
                  {"supply_pressure_mpa", job.point->supply_pressure_mpa}};
  }
  nlohmann::json overrides = nlohmann::json::object();
  for (const ConfigOverride& o : job.overrides) overrides[o.key] = o.value;
  j["overrides"] = overrides;
  j["cycles"] = job.cycles;
  j["wall_s"] = wall_s;
  if (ok) {
    j["result"] = result;
  } else {
    j["error"] = error;
  }
  return j;
}

namespace {

// What the workers share with the thread that reports progress.
struct PoolState {
  std::mutex mutex;
  std::condition_variable changed;
  int finished = 0, failed = 0, abandoned = 0, running = 0, active_workers = 0;
  double finished_cost = 0.0;  // sum of the finished jobs' cost hints
  std::exception_ptr write_error;
};

}  // namespace

StudyOutcome RunStudy(const std::vector<StudyJob>& jobs, const JobFunction& run,
                      const StudyOptions& o) {
  SingleProcess alone;
  RankGroup& ranks = o.ranks != nullptr ? *o.ranks : alone;
  std::unordered_map<std::string, std::size_t> index_of;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const auto [it, fresh] = index_of.emplace(jobs[i].id, i);
    if (!fresh) {
      throw InputError(fmt::format("study job '{}' given twice ({} and {})", jobs[i].id,
                                   jobs[it->second].origin, jobs[i].origin));
    }
  }

  ResultStore store(o.results_dir, o.header);
  if (!o.resume && store.HasParts()) {
    throw InputError(
        fmt::format("{} already holds study results: resume the study, or remove "
                    "the folder to start afresh",
                    o.results_dir));
  }
  const std::map<std::string, JobRecord> before =
      o.resume ? store.ReadAll() : std::map<std::string, JobRecord>{};
  ranks.Barrier();  // every rank has read the results before any rank writes
  store.OpenPart(ranks.rank(), ranks.size());

  StudyOutcome out;
  std::vector<double> costs;
  for (const StudyJob& j : jobs) {
    costs.push_back(j.cost_hint);
    out.done_before += before.count(j.id) ? 1 : 0;
  }
  const std::vector<std::size_t> mine = PartitionJobs(costs, ranks.rank(), ranks.size());
  std::vector<std::size_t> pending;
  for (std::size_t i : mine) {
    if (!before.count(jobs[i].id)) pending.push_back(i);
  }

  ProgressOptions po = o.progress;
  po.enabled = po.enabled && ranks.rank() == 0;
  if (ranks.size() > 1) po.label += fmt::format(" (rank 0 of {})", ranks.size());
  double pending_cost = 0.0;
  for (std::size_t i : pending) pending_cost += jobs[i].cost_hint;
  ProgressReporter progress(po, static_cast<int>(mine.size()),
                            static_cast<int>(mine.size() - pending.size()), pending_cost);

  std::atomic<bool> never{false};
  std::atomic<bool> halt{false};  // a write error
  const std::atomic<bool>& stop_taking = o.stop != nullptr ? o.stop->stop_taking : never;
  const std::atomic<bool>& abandon = o.stop != nullptr ? o.stop->abandon : never;
  JobContext context;
  context.abandon = &abandon;

  PoolState state;
  std::atomic<std::size_t> next{0};
  auto worker = [&] {
    for (;;) {
      if (stop_taking.load() || halt.load()) break;
      const std::size_t k = next.fetch_add(1);
      if (k >= pending.size()) break;
      const StudyJob& job = jobs[pending[k]];
      {
        std::lock_guard<std::mutex> lock(state.mutex);
        ++state.running;
      }
      const auto t0 = std::chrono::steady_clock::now();
      nlohmann::json result;
      std::string error;
      bool ok = false;
      try {
        result = run(job, context);
        ok = true;
      } catch (const std::exception& e) {
        error = e.what();
      } catch (...) {
        error = "unknown error";
      }
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const bool abandoned = abandon.load();
      if (!abandoned) {
        try {
          store.Append(MakeJobRecord(job, ok, result, error, wall));
        } catch (...) {
          std::lock_guard<std::mutex> lock(state.mutex);
          if (!state.write_error) state.write_error = std::current_exception();
          halt.store(true);
        }
      }
      std::lock_guard<std::mutex> lock(state.mutex);
      --state.running;
      if (abandoned) {
        ++state.abandoned;
      } else if (!halt.load()) {
        ++state.finished;
        state.failed += ok ? 0 : 1;
        state.finished_cost += job.cost_hint;
      }
      state.changed.notify_all();
    }
    std::lock_guard<std::mutex> lock(state.mutex);
    --state.active_workers;
    state.changed.notify_all();
  };

  const int threads = std::min(ResolveThreadCount(o.threads), static_cast<int>(pending.size()));
  std::vector<std::thread> pool;
  state.active_workers = threads;
  for (int t = 0; t < threads; ++t) pool.emplace_back(worker);

  progress.Update(0, 0, 0.0, true);
  bool told_stop = false, told_abandon = false;
  {
    std::unique_lock<std::mutex> lock(state.mutex);
    while (state.active_workers > 0) {
      state.changed.wait_for(lock, std::chrono::milliseconds(100));
      const int finished = state.finished, failed = state.failed, running = state.running;
      const double finished_cost = state.finished_cost;
      lock.unlock();
      if (stop_taking.load() && !told_stop) {
        told_stop = true;
        progress.Note(
            fmt::format("stopping: no new jobs; {} running job(s) will finish (Ctrl-C "
                        "again to abandon them)",
                        running));
      }
      if (abandon.load() && !told_abandon) {
        told_abandon = true;
        progress.Note(fmt::format("abandoning {} running job(s)", running));
      }
      progress.Update(finished, failed, finished_cost);
      lock.lock();
    }
  }
  for (std::thread& t : pool) t.join();
  progress.Finish(state.finished, state.failed, state.finished_cost);
  if (state.write_error) std::rethrow_exception(state.write_error);

  out.finished_now = state.finished;
  out.failed_now = state.failed;
  out.abandoned_now = state.abandoned;
  const bool stopped_early = next.load() < pending.size() || state.abandoned > 0;
  ranks.Barrier();  // every rank has written all it will
  out.interrupted = ranks.AnyOf(stopped_early);
  const std::map<std::string, JobRecord> all = store.ReadAll();
  out.records.resize(jobs.size());
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (const auto it = all.find(jobs[i].id); it != all.end()) out.records[i] = it->second;
  }
  return out;
}

}  // namespace digihyd
