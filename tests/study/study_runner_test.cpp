#include "study/study_runner.h"

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>

#include <gtest/gtest.h>

#include "core/config.h"
#include "tests/core/error_message.h"

namespace digihyd {
namespace {

using test_support::Contains;
using test_support::ErrorOf;

std::vector<StudyJob> Jobs(int n) {
  std::vector<StudyJob> jobs;
  for (int i = 0; i < n; ++i) {
    StudyJob j;
    j.id = "job" + std::to_string(i);
    j.overrides = {{"x", std::to_string(i)}};
    j.cycles = 2;
    j.cost_hint = 1.0 + (i % 3);  // the run order differs from the list order
    j.origin = "test #" + std::to_string(i);
    jobs.push_back(j);
  }
  return jobs;
}

// A job whose result depends on the job only; it sleeps a job-dependent time so that the
// completion order differs from the list order when there are several threads.
nlohmann::json Square(const StudyJob& job, const JobContext&) {
  const int x = std::stoi(job.overrides.at(0).value);
  std::this_thread::sleep_for(std::chrono::milliseconds((7 * x) % 5));
  if (x % 4 == 3) throw std::runtime_error("diverged at x=" + std::to_string(x));
  return {{"square", x * x}};
}

class StudyRunnerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (std::filesystem::temp_directory_path() /
            ("digihyd-runner-" +
             std::string(::testing::UnitTest::GetInstance()->current_test_info()->name())))
               .string();
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  StudyOptions Options(int threads, const std::string& sub, bool resume = false) const {
    StudyOptions o;
    o.threads = threads;
    o.resume = resume;
    o.results_dir = dir_ + "/" + sub;
    o.header = {{"command", "test"}};
    o.progress.enabled = false;
    return o;
  }

  // The records without wall_s (the one field that differs between runs).
  static std::vector<nlohmann::json> Lines(const StudyOutcome& out) {
    std::vector<nlohmann::json> v;
    for (const auto& r : out.records) {
      nlohmann::json line = r ? r->line : nlohmann::json();
      if (line.is_object()) line.erase("wall_s");
      v.push_back(line);
    }
    return v;
  }

  std::string dir_;
};

TEST_F(StudyRunnerTest, RecordsEveryJobInListOrderWhateverTheThreadCount) {
  const std::vector<StudyJob> jobs = Jobs(12);
  const StudyOutcome one = RunStudy(jobs, Square, Options(1, "one"));
  const StudyOutcome four = RunStudy(jobs, Square, Options(4, "four"));
  ASSERT_TRUE(one.Complete());
  ASSERT_TRUE(four.Complete());
  EXPECT_EQ(one.finished_now, 12);
  EXPECT_FALSE(one.interrupted);
  EXPECT_EQ(Lines(one), Lines(four));
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    EXPECT_EQ(one.records[i]->id, jobs[i].id);
  }
  EXPECT_EQ(one.records[5]->result.at("square").get<int>(), 25);
  EXPECT_EQ(one.records[5]->line.at("overrides").at("x"), "5");
}

TEST_F(StudyRunnerTest, AThrowingJobIsRecordedAsFailedAndTheStudyGoesOn) {
  const StudyOutcome out = RunStudy(Jobs(8), Square, Options(2, "f"));
  ASSERT_TRUE(out.Complete());
  EXPECT_EQ(out.Failed(), 2);  // x = 3 and 7
  EXPECT_EQ(out.failed_now, 2);
  EXPECT_FALSE(out.records[3]->ok);
  EXPECT_EQ(out.records[3]->error, "diverged at x=3");
  EXPECT_EQ(out.records[3]->line.at("status"), "failed");
  EXPECT_TRUE(out.records[4]->ok);
}

TEST_F(StudyRunnerTest, ResumeSkipsFinishedJobsAndGivesTheUninterruptedResults) {
  const std::vector<StudyJob> jobs = Jobs(10);
  const StudyOutcome whole = RunStudy(jobs, Square, Options(2, "whole"));

  // Interrupted after 4 jobs: the job function asks the study to stop, as Ctrl-C would.
  StopRequest stop;
  std::atomic<int> calls{0};
  auto stopping = [&](const StudyJob& job, const JobContext& c) {
    if (++calls == 4) stop.stop_taking.store(true);
    return Square(job, c);
  };
  StudyOptions first = Options(1, "resumed");
  first.stop = &stop;
  const StudyOutcome part = RunStudy(jobs, stopping, first);
  EXPECT_TRUE(part.interrupted);
  EXPECT_FALSE(part.Complete());
  EXPECT_EQ(part.Finished(), 4);

  std::set<std::string> rerun;
  std::mutex rerun_mutex;  // three worker threads record into it
  auto counting = [&](const StudyJob& job, const JobContext& c) {
    {
      const std::lock_guard<std::mutex> lock(rerun_mutex);
      rerun.insert(job.id);
    }
    return Square(job, c);
  };
  const StudyOutcome rest = RunStudy(jobs, counting, Options(3, "resumed", true));
  EXPECT_FALSE(rest.interrupted);
  ASSERT_TRUE(rest.Complete());
  EXPECT_EQ(rest.done_before, 4);
  EXPECT_EQ(rest.finished_now, 6);
  EXPECT_EQ(rerun.size(), 6u);
  for (const auto& r : part.records) {
    if (r) {
      EXPECT_EQ(rerun.count(r->id), 0u) << r->id << " ran twice";
    }
  }
  EXPECT_EQ(Lines(rest), Lines(whole));
}

TEST_F(StudyRunnerTest, ResumeAfterAKillWithATruncatedLastLine) {
  const std::vector<StudyJob> jobs = Jobs(5);
  const StudyOutcome whole = RunStudy(jobs, Square, Options(1, "whole"));
  // A study killed while writing its third record.
  StudyOptions o = Options(1, "killed");
  StopRequest stop;
  o.stop = &stop;
  std::atomic<int> calls{0};
  RunStudy(
      jobs,
      [&](const StudyJob& job, const JobContext& c) {
        if (++calls == 2) stop.stop_taking.store(true);
        return Square(job, c);
      },
      o);
  std::ofstream(o.results_dir + "/results.jsonl", std::ios::app) << "{\"id\": \"job4\", \"sta";
  const StudyOutcome rest = RunStudy(jobs, Square, Options(2, "killed", true));
  ASSERT_TRUE(rest.Complete());
  EXPECT_EQ(rest.done_before, 2);
  EXPECT_EQ(Lines(rest), Lines(whole));
}

TEST_F(StudyRunnerTest, AbandonedJobsAreNotRecorded) {
  StopRequest stop;
  StudyOptions o = Options(2, "abandon");
  o.stop = &stop;
  std::atomic<int> started{0};
  auto long_job = [&](const StudyJob& job, const JobContext& c) -> nlohmann::json {
    if (++started == 2) {
      stop.stop_taking.store(true);
      stop.abandon.store(true);
    }
    // A long job that stops when the study abandons it, as RunClosedLoop does.
    for (int k = 0; k < 2000 && !c.abandon->load(); ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (c.abandon->load()) throw std::runtime_error("cancelled");
    return {{"id", job.id}};
  };
  const StudyOutcome out = RunStudy(Jobs(6), long_job, o);
  EXPECT_TRUE(out.interrupted);
  EXPECT_EQ(out.Finished(), 0);
  EXPECT_EQ(out.abandoned_now, 2);
}

TEST_F(StudyRunnerTest, BadStudiesAreRefusedBeforeAnythingRuns) {
  std::vector<StudyJob> jobs = Jobs(3);
  jobs[2].id = jobs[0].id;
  int calls = 0;
  auto count = [&](const StudyJob& j, const JobContext& c) {
    ++calls;
    return Square(j, c);
  };
  const std::string twice = ErrorOf([&] { RunStudy(jobs, count, Options(1, "twice")); });
  EXPECT_TRUE(Contains(twice, "study job 'job0' given twice (test #0 and test #2)")) << twice;

  RunStudy(Jobs(2), Square, Options(1, "again"));
  const std::string exists = ErrorOf([&] { RunStudy(Jobs(2), count, Options(1, "again")); });
  EXPECT_TRUE(Contains(exists, "already holds study results")) << exists;

  StudyOptions other = Options(1, "again", true);
  other.header = {{"command", "other"}};
  const std::string differs = ErrorOf([&] { RunStudy(Jobs(2), count, other); });
  EXPECT_TRUE(Contains(differs, "results of a different study")) << differs;
  EXPECT_EQ(calls, 0);
}

TEST_F(StudyRunnerTest, RanksTogetherRunEveryJobOnce) {
  // Three ranks simulated one after another in one process: each runs its share and writes
  // its own part; the last reads back every job.
  class FakeRanks final : public RankGroup {
   public:
    FakeRanks(int rank, int size) : rank_(rank), size_(size) {}
    int rank() const override { return rank_; }
    int size() const override { return size_; }
    void Barrier() override {}
    bool AnyOf(bool local) override { return local; }

   private:
    int rank_, size_;
  };
  const std::vector<StudyJob> jobs = Jobs(10);
  const StudyOutcome single = RunStudy(jobs, Square, Options(2, "single"));
  std::multiset<std::string> ran;
  std::mutex ran_mutex;  // two worker threads per rank record into it
  StudyOutcome last;
  for (int rank = 0; rank < 3; ++rank) {
    FakeRanks ranks(rank, 3);
    StudyOptions o = Options(2, "ranks", rank > 0);
    o.ranks = &ranks;
    last = RunStudy(
        jobs,
        [&](const StudyJob& j, const JobContext& c) {
          {
            const std::lock_guard<std::mutex> lock(ran_mutex);
            ran.insert(j.id);
          }
          return Square(j, c);
        },
        o);
  }
  EXPECT_EQ(ran.size(), 10u);
  for (const StudyJob& j : jobs) EXPECT_EQ(ran.count(j.id), 1u) << j.id;
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/ranks/results.rank2.jsonl"));
  ASSERT_TRUE(last.Complete());
  EXPECT_EQ(Lines(last), Lines(single));
}

TEST(StudyRunnerThreads, ZeroMeansEveryCore) {
  EXPECT_GE(ResolveThreadCount(0), 1);
  EXPECT_EQ(ResolveThreadCount(3), 3);
}

}  // namespace
}  // namespace digihyd
