// The state-feedback controller and the ILC layer (mbdc/ilc.h) in closed loop on the default
// exhaust case (controllers.md §4; issue: the error sum falls and +-0.5 mm is reached within 60
// cycles, for P+ILC and MBDC 3+3+ILC; an aggressive gain diverges without supervision and is
// stopped with it).

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim/closed_loop.h"
#include "sim/run_config.h"

namespace digihyd {
namespace {

std::string Configs() {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return std::string(s ? s : ".") + "/configs/";
}

RunResult RunCase(const std::string& file, int cycles, const std::vector<std::string>& sets) {
  const RunConfig base = LoadRunConfig(Configs() + file);
  std::vector<ConfigOverride> o;
  for (const std::string& s : sets) o.push_back(ParseConfigOverride(s));
  const RunConfig cfg = ParseRunConfig(base.yaml_text, base.source, o);
  RunOptions ro;
  ro.cycles = cycles;
  ro.record_trace = false;
  return RunClosedLoop(cfg, ro);
}

double Rms(const RunResult& r, int i) { return r.cycles[i].metrics.rms_tracking_error_m; }
double Max(const RunResult& r, int i) { return r.cycles[i].metrics.max_abs_tracking_error_m; }

int FirstWithin(const RunResult& r, double bound_m) {
  for (std::size_t i = 0; i < r.cycles.size(); ++i) {
    if (Max(r, static_cast<int>(i)) <= bound_m) return static_cast<int>(i);
  }
  return -1;
}

int Events(const RunResult& r, const std::string& kind) {
  return static_cast<int>(std::count_if(r.events.begin(), r.events.end(),
                                        [&](const RunEvent& e) { return e.kind == kind; }));
}

TEST(ClosedLoopIlcTest, PPlusIlcLearnsOnTheDefaultExhaustCase) {
  const int n = 25;
  const RunResult p = RunCase("w20-exhaust-p.yaml", n, {});
  const RunResult ilc = RunCase("w20-exhaust-p.yaml", n, {"controller.ilc.enabled=true"});
  // The same first cycle (nothing learned yet), then the error falls below what P settles at.
  EXPECT_DOUBLE_EQ(Rms(ilc, 0), Rms(p, 0));
  EXPECT_LT(Rms(ilc, n - 1), 0.8 * Rms(p, n - 1));
  EXPECT_LT(Rms(ilc, n - 1), 0.8 * Rms(ilc, 1));
  EXPECT_LT(Max(ilc, n - 1), Max(p, n - 1));
  const int first = FirstWithin(ilc, 0.5e-3);
  ASSERT_GE(first, 0);
  EXPECT_LT(first, 60);
  for (int i = first; i < n; ++i) EXPECT_LE(Max(ilc, i), 0.5e-3) << "cycle " << i;
  EXPECT_EQ(Events(ilc, "ilc_reset"), 0);
}

TEST(ClosedLoopIlcTest, MbdcPlusIlcReachesHalfAMillimetre) {
  const RunResult r = RunCase("w20-exhaust-3p3.yaml", 12, {"controller.ilc.enabled=true"});
  const int first = FirstWithin(r, 0.5e-3);
  ASSERT_GE(first, 0);
  EXPECT_LT(first, 60);
}

TEST(ClosedLoopIlcTest, AggressiveGainDivergesWithoutSupervisionAndIsStoppedWithIt) {
  const std::vector<std::string> aggressive = {"controller.ilc.enabled=true",
                                               "controller.ilc.gain=1.5",
                                               "controller.ilc.q_filter_cutoff_harmonic=0"};
  std::vector<std::string> free = aggressive;
  free.push_back("controller.ilc.supervision=false");
  const int n = 12;
  const RunResult a = RunCase("w20-exhaust-p.yaml", n, free);
  const RunResult b = RunCase("w20-exhaust-p.yaml", n, aggressive);
  EXPECT_GT(Rms(a, n - 1), 2.0 * Rms(a, 1)) << "unsupervised learning should diverge";
  EXPECT_GE(Events(b, "ilc_stopped") + Events(b, "ilc_reset"), 1);
  EXPECT_LT(Rms(b, n - 1), 0.5 * Rms(a, n - 1));
}

TEST(ClosedLoopIlcTest, LearnedReferenceIsSavedAndStartsTheNextRun) {
  const std::string store =
      (std::filesystem::temp_directory_path() / "digihyd_closed_loop_ilc_store.csv").string();
  std::filesystem::remove(store);
  const std::vector<std::string> sets = {"controller.ilc.enabled=true",
                                         "controller.ilc.store_file=" + store};
  const RunResult first = RunCase("w20-exhaust-p.yaml", 6, sets);
  ASSERT_TRUE(std::filesystem::exists(store));
  // A second run at 880 rpm starts from the 900 rpm point's learned reference: its first cycle
  // is already better than a fresh start's.
  std::vector<std::string> near = sets;
  near.push_back("engine.rpm=880");
  const RunResult warm = RunCase("w20-exhaust-p.yaml", 1, near);
  const RunResult cold = RunCase("w20-exhaust-p.yaml", 1, {"engine.rpm=880"});
  EXPECT_LT(Rms(warm, 0), Rms(cold, 0));
  std::filesystem::remove(store);
}

TEST(ClosedLoopStateFeedbackTest, TracksTheDefaultExhaustPoint) {
  // configs/w20-exhaust-state.yaml: 0.49 mm max, 0.21 mm rms, seating 0.32 m/s at cycle 10.
  const RunResult r = RunCase("w20-exhaust-state.yaml", 10, {});
  const CycleMetrics& m = r.cycles.back().metrics;
  EXPECT_EQ(r.controller, "state");
  EXPECT_LE(m.max_abs_tracking_error_m, 0.5e-3);
  EXPECT_LT(m.rms_tracking_error_m, 0.25e-3);
  EXPECT_LT(m.seating_velocity_m_s, 0.5);
  EXPECT_GT(m.max_lift_m, 0.0165);
}

}  // namespace
}  // namespace digihyd
