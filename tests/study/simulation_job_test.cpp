#include "study/simulation_job.h"

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "core/config.h"
#include "sim/closed_loop.h"
#include "study/study_runner.h"
#include "tests/core/error_message.h"

namespace digihyd {
namespace {

using test_support::Contains;
using test_support::ErrorOf;

std::shared_ptr<const ConfigSource> DefaultConfig() {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::make_shared<const ConfigSource>(
      ConfigSource::FromFile(std::string(s ? s : ".") + "/configs/w20-exhaust-3p3.yaml"));
}

StudyJob Job(const OperatingPoint& p, int cycles) {
  StudyJob j;
  j.id = PointId(p);
  j.base = DefaultConfig();
  j.point = p;
  j.cycles = cycles;
  j.cost_hint = SimulationCostHint(cycles, p.rpm);
  return j;
}

TEST(SimulationJobTest, ConfigurationCarriesThePointAndTheOverrides) {
  StudyJob j = Job({8.5, 820.0, 1.4, 28.0}, 2);
  j.overrides = {ParseConfigOverride("controller.mbdc.request_lead_ms=0.4")};
  const RunConfig c = BuildJobConfig(j);
  EXPECT_NEAR(c.profile.MaxLiftM(), 8.5e-3, 1e-12);
  EXPECT_DOUBLE_EQ(c.engine.rpm, 820.0);
  EXPECT_DOUBLE_EQ(c.plant.supply.set_pressure_pa, 28e6);
  EXPECT_NEAR(c.cylinder_pressure.DifferentialPa(c.profile.OpenStartDeg()), 1.4e6, 2e3);
  EXPECT_NEAR(c.controller.mbdc.request_lead_s, 0.4e-3, 1e-12);
}

TEST(SimulationJobTest, BadOverrideNamesIt) {
  StudyJob j = Job({17.0, 900.0, 2.0, 25.0}, 1);
  j.overrides = {ParseConfigOverride("engine.rpmm=400")};
  const std::string msg = ErrorOf([&] { BuildJobConfig(j); });
  EXPECT_TRUE(Contains(msg, "override 'engine.rpmm=400'")) << msg;
  EXPECT_TRUE(Contains(ErrorOf([] { CheckCycleMetricNames({"max_abs_tracking_eror_m"}); }),
                       "unknown cycle metric 'max_abs_tracking_eror_m'"));
}

TEST(SimulationJobTest, RecordsTheAskedMetricsOfTheLastCycles) {
  SimulationJobOptions o;
  o.recorded_cycles = 2;
  o.metrics = {"max_abs_tracking_error_m", "peak_error"};
  const nlohmann::json r = SimulationJobFunction(o)(Job({17.0, 900.0, 2.0, 25.0}, 3), JobContext{});
  EXPECT_EQ(r.at("cycles_run"), 3);
  EXPECT_EQ(r.at("controller"), "mbdc");
  const nlohmann::json& cycles = r.at("per_cycle");
  ASSERT_EQ(cycles.size(), 2u);
  EXPECT_EQ(cycles[0].at("cycle").get<int>() + 1, cycles[1].at("cycle").get<int>());
  EXPECT_EQ(cycles[1].size(), 3u);  // cycle and the two metrics
  const double e = cycles[1].at("max_abs_tracking_error_m").get<double>();
  EXPECT_GT(e, 0.0);
  EXPECT_LT(e, 5e-3);
  EXPECT_TRUE(cycles[1].at("peak_error").contains("flow_limited"));
}

TEST(SimulationJobTest, AbandonStopsTheRun) {
  std::atomic<bool> abandon{true};
  JobContext c;
  c.abandon = &abandon;
  EXPECT_THROW(RunSimulationJob(Job({17.0, 900.0, 2.0, 25.0}, 2), c, {}), RunCancelled);
}

TEST(SimulationJobTest, ThreadedStudyGivesTheSerialResults) {
  // Two real points of two cycles: the simulation shares nothing between threads.
  const std::vector<StudyJob> jobs = {Job({8.5, 900.0, 0.0, 22.0}, 2),
                                      Job({17.0, 900.0, 2.8, 22.0}, 2)};
  SimulationJobOptions o;
  o.metrics = {"max_abs_tracking_error_m", "seating_velocity_m_s"};
  const std::string dir =
      (std::filesystem::temp_directory_path() / "digihyd-simulation-job-test").string();
  std::filesystem::remove_all(dir);
  std::vector<nlohmann::json> results[2];
  for (int threads : {1, 2}) {
    StudyOptions so;
    so.threads = threads;
    so.results_dir = dir + "/" + std::to_string(threads);
    so.progress.enabled = false;
    const StudyOutcome out = RunStudy(jobs, SimulationJobFunction(o), so);
    ASSERT_TRUE(out.Complete());
    for (const auto& r : out.records) {
      ASSERT_TRUE(r->ok) << r->error;
      results[threads - 1].push_back(r->result);
    }
  }
  std::filesystem::remove_all(dir);
  EXPECT_EQ(results[0], results[1]);
  EXPECT_NE(results[0][0], results[0][1]);  // the points differ
}

}  // namespace
}  // namespace digihyd
