// The sizing study: fault scenarios, job ids, the job function's verdicts (JudgeCycle on every
// settled cycle), scoring (a failed run ranks worst) and the ranking order.

#include "size/sizing_study.h"

#include <cmath>
#include <cstdlib>
#include <set>

#include <gtest/gtest.h>

#include "sim/run_config.h"
#include "study/simulation_job.h"

namespace digihyd {
namespace {

std::string SourceDir() {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return s ? s : ".";
}

SizingSettings Settings(std::vector<OperatingPoint> points, FaultSet faults, int cycles,
                        int settled) {
  SizingSettings s;
  s.base = std::make_shared<const ConfigSource>(
      ConfigSource::FromFile(SourceDir() + "/configs/w20-exhaust-3p3.yaml"));
  s.base_banks = ParseRunConfig(s.base->yaml_text, s.base->name).banks;
  s.grid.name = "test";
  for (std::size_t i = 0; i < points.size(); ++i) {
    s.grid.points.push_back(points[i]);
    s.grid.origins.push_back("test #" + std::to_string(i + 1));
  }
  s.faults = faults;
  s.cycles = cycles;
  s.settled_cycles = settled;
  return s;
}

TEST(SizingStudyTest, FaultScenariosOneValveAtATime) {
  EXPECT_EQ(FaultScenarios(FaultSet::kNone, 3, 3).size(), 1u);
  const auto closed = FaultScenarios(FaultSet::kStuckClosed, 3, 2);
  ASSERT_EQ(closed.size(), 6u);
  EXPECT_EQ(closed[0].name, "none");
  EXPECT_EQ(closed[1].name, "P1 stuck closed");
  EXPECT_EQ(closed[5].name, "T2 stuck closed");
  const auto all = FaultScenarios(FaultSet::kAll, 2, 2);
  ASSERT_EQ(all.size(), 9u);
  EXPECT_EQ(all[8].name, "T2 stuck open");
  EXPECT_EQ(all[8].kind, "stuck_open");
  EXPECT_THROW(ParseFaultSet("some"), InputError);
}

TEST(SizingStudyTest, JobsCoverScenariosTimesPointsWithStableDistinctIds) {
  const SizingSettings s =
      Settings({OperatingPoint{}, OperatingPoint{8.5, 400, 0, 22}}, FaultSet::kStuckClosed, 3, 2);
  const BankCandidate c{{2.5, 5}, {4.5, 9}};
  const std::vector<StudyJob> jobs = CandidateJobs(s, c);
  ASSERT_EQ(jobs.size(), 5u * 2u);
  std::set<std::string> ids;
  for (const StudyJob& j : jobs) ids.insert(j.id);
  EXPECT_EQ(ids.size(), jobs.size());
  EXPECT_EQ(jobs[2].id,
            "P=2.5,5;T=4.5,9|fault=P1 stuck closed|lift_mm=17,rpm=900,dp_evo_mpa=2,"
            "supply_pressure_mpa=25");
  // Each job's configuration is valid and carries the fault.
  const RunConfig r = BuildJobConfig(jobs[2]);
  ASSERT_EQ(r.banks.supply_bank.scheduled_faults.size(), 1u);
  EXPECT_EQ(r.banks.supply_bank.scheduled_faults[0].valve, 0);
  EXPECT_EQ(r.banks.supply_bank.scheduled_faults[0].kind, ValveFault::kStuckClosed);
  EXPECT_EQ(r.banks.supply_bank.valves.size(), 2u);
}

// dp_evo 2.8 MPa at 22 MPa supply with a tiny supply edge: the valve cannot follow the lift.
// That is a failing point with its reasons, not an error.
TEST(SizingStudyTest, BankThatCannotOpenIsAFailingPointNotACrash) {
  const SizingSettings s = Settings({OperatingPoint{17, 900, 2.8, 22}}, FaultSet::kNone, 3, 2);
  const BankCandidate tiny{{0.1, 0.2}, {4.5, 9, 18}};
  const std::vector<StudyJob> jobs = CandidateJobs(s, tiny);
  ASSERT_EQ(jobs.size(), 1u);
  const nlohmann::json result = SizingJobFunction(2)(jobs[0], JobContext{});
  ASSERT_EQ(result.at("per_cycle").size(), 2u);
  JobRecord rec;
  rec.id = jobs[0].id;
  rec.ok = true;
  rec.result = result;
  const CandidateScore score = ScoreCandidate(s, tiny, {rec});
  EXPECT_TRUE(score.complete);
  EXPECT_EQ(score.points_total, 1);
  EXPECT_EQ(score.points_meeting, 0);
  ASSERT_EQ(score.nominal.size(), 1u);
  const PointScore& p = score.nominal[0];
  EXPECT_TRUE(p.ran);
  EXPECT_GT(p.worst_error_m, 2e-3);  // far off the 17 mm lift
  EXPECT_NE(std::find(p.missed.begin(), p.missed.end(), "tracking"), p.missed.end());
  EXPECT_TRUE(p.worst_flow_limited);  // every supply valve open at the peak
}

// The same bank with its larger supply valve stuck closed: the controller opens the one valve
// left, and a peak with every valve that can move open is flow-limited (it was reported
// controller-limited, as if the stuck valve could still have been opened).
TEST(SizingStudyTest, PeakWithEveryWorkingValveOpenIsFlowLimitedUnderAFault) {
  const SizingSettings s =
      Settings({OperatingPoint{17, 900, 2.8, 22}}, FaultSet::kStuckClosed, 3, 2);
  const BankCandidate tiny{{0.1, 0.2}, {4.5, 9, 18}};
  const std::vector<StudyJob> jobs = CandidateJobs(s, tiny);
  ASSERT_EQ(jobs.size(), 6u);
  ASSERT_NE(jobs[2].id.find("P2 stuck closed"), std::string::npos);
  const nlohmann::json result = SizingJobFunction(2)(jobs[2], JobContext{});
  ASSERT_EQ(result.at("per_cycle").size(), 2u);
  for (const nlohmann::json& cycle : result.at("per_cycle")) {
    EXPECT_GT(cycle.at("max_abs_tracking_error_m").get<double>(), 2e-3);
    EXPECT_TRUE(cycle.at("flow_limited").get<bool>());
  }
}

TEST(SizingStudyTest, FailedRunRanksWorstAndRankingIsLexicographic) {
  const SizingSettings s = Settings({OperatingPoint{}}, FaultSet::kNone, 3, 2);
  const BankCandidate c{{2.5}, {4.5}};
  JobRecord failed;
  failed.ok = false;
  failed.error = "diverged";
  const CandidateScore f = ScoreCandidate(s, c, {failed});
  EXPECT_TRUE(std::isinf(f.worst_case_error_m));
  EXPECT_EQ(f.nominal[0].error, "diverged");
  CandidateScore a, b;
  a.id = "a";
  b.id = "b";
  a.worst_case_error_m = b.worst_case_error_m = 0.4e-3;
  a.points_meeting = 3;
  b.points_meeting = 4;
  EXPECT_TRUE(RanksBefore(b, a));
  b.points_meeting = 3;
  a.pump_energy_j = 290;
  b.pump_energy_j = 300;
  EXPECT_TRUE(RanksBefore(a, b));
  EXPECT_TRUE(RanksBefore(a, f));
  EXPECT_FALSE(RanksBefore(f, a));
}

}  // namespace
}  // namespace digihyd
