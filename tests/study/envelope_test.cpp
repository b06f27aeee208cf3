#include "study/envelope.h"

#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "core/csv.h"

namespace digihyd {
namespace {

// One recorded cycle as RunSimulationJob stores it (null = NaN).
nlohmann::json Cycle(int n, double e_mm, double seat, double open_ms = 10.0, double close_ms = 10.5,
                     bool flow_limited = false, double target_ms = 10.81,
                     double closed_phase_lift_um = 5.0) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  const bool seated = closed_phase_lift_um <= 20.0;
  return {{"cycle", n},
          {"seated", seated},
          {"closed_phase",
           {{"judged", true},
            {"complete", true},
            {"duration_s", 0.05},
            {"unseated_fraction", seated ? 0.0 : 0.8},
            {"max_valve_lift_m", closed_phase_lift_um * 1e-6}}},
          {"max_abs_tracking_error_m", num(e_mm * 1e-3)},
          {"rms_tracking_error_m", num(e_mm * 0.4e-3)},
          {"peak_error",
           {{"crank_deg", 100.0 + n}, {"phase", "closing"}, {"flow_limited", flow_limited}}},
          {"seating_velocity_m_s", num(seat)},
          {"opening_duration_s", num(open_ms * 1e-3)},
          {"closing_duration_s", num(close_ms * 1e-3)},
          {"target_opening_duration_s", target_ms * 1e-3},
          {"target_closing_duration_s", target_ms * 1e-3}};
}

JobRecord Ok(std::vector<nlohmann::json> cycles) {
  return JobRecord{"p", true, "", {{"per_cycle", cycles}}, {}};
}

StudyJob Job(const OperatingPoint& p = {8.5, 400.0, 0.0, 22.0}) {
  StudyJob j;
  j.point = p;
  j.id = PointId(p);
  return j;
}

std::vector<std::string> Misses(const nlohmann::json& cycle) {
  return SummarizeEnvelopePoint(Job(), Ok({cycle}), Requirements{}).misses;
}

TEST(EnvelopeTest, RecordReadsBackWhatJudgeCycleNeeds) {
  const CycleMetrics m = RecordedCycleMetrics(Cycle(3, 0.42, 0.1, 10.0, 10.5, true, 10.81, 300));
  EXPECT_EQ(m.cycle, 3);
  EXPECT_DOUBLE_EQ(m.max_abs_tracking_error_m, 0.42e-3);
  EXPECT_DOUBLE_EQ(m.seating_velocity_m_s, 0.1);
  EXPECT_DOUBLE_EQ(m.closing_duration_s, 10.5e-3);
  EXPECT_TRUE(m.peak_error_flow_limited);
  EXPECT_TRUE(m.closed_phase.judged);
  EXPECT_FALSE(m.closed_phase.seated());
  EXPECT_DOUBLE_EQ(m.closed_phase.max_valve_lift_m, 300e-6);
  EXPECT_TRUE(RecordedCycleMetrics(Cycle(3, 0.42, 0.1)).closed_phase.seated());
  nlohmann::json not_judged = Cycle(0, 0.42, 0.1);
  not_judged["seated"] = nullptr;
  EXPECT_FALSE(RecordedCycleMetrics(not_judged).closed_phase.judged);
}

TEST(EnvelopeTest, JudgesEachRequirementAsJudgeCycleDoes) {
  EXPECT_TRUE(Misses(Cycle(1, 0.42, 0.10)).empty());
  EXPECT_TRUE(Misses(Cycle(1, 0.5, 0.49, 15.0, 15.0)).empty());
  // A slower profile (400 rpm: 24.3 ms from 2 to 98 %) is not held to 15 ms...
  EXPECT_TRUE(Misses(Cycle(1, 0.4, 0.1, 25.0, 26.0, false, 24.3)).empty());
  // ...and, as JudgeCycle has it, not even to crossing 98 % (tracking judges that profile).
  EXPECT_TRUE(Misses(Cycle(1, 0.4, 0.1, 25.0, NAN, false, 24.3)).empty());
  struct Case {
    nlohmann::json cycle;
    const char* kind;
  };
  for (const Case& c :
       {Case{Cycle(1, 0.62, 0.1), "tracking"}, Case{Cycle(1, 0.4, 0.5), "seating_velocity"},
        Case{Cycle(1, 0.4, NAN), "seating_velocity"},
        Case{Cycle(1, 0.4, 0.1, 10.0, 10.5, false, 10.81, 300), "seated"},
        Case{Cycle(1, 0.4, 0.1, 15.2), "opening_duration"},
        Case{Cycle(1, 0.4, 0.1, 10.0, 133.0), "closing_duration"},
        Case{Cycle(1, 0.4, 0.1, 10.0, NAN), "closing_duration"}}) {
    SCOPED_TRACE(c.cycle.dump());
    EXPECT_EQ(Misses(c.cycle), std::vector<std::string>{c.kind});
  }
}

TEST(EnvelopeTest, HoveringValveIsNotSeated) {
  // The hovering valve: on target in the window, 0.3 mm off its seat between events.
  const EnvelopePoint p = SummarizeEnvelopePoint(
      Job(), Ok({Cycle(11, 0.3, 0.1), Cycle(12, 0.3, 0.1, 10.0, 10.5, false, 10.81, 300)}),
      Requirements{});
  EXPECT_TRUE(p.WithinTracking());
  EXPECT_FALSE(p.Seated());
  EXPECT_FALSE(p.Pass());
  EXPECT_EQ(p.cycles_unseated, 1);
  EXPECT_DOUBLE_EQ(p.worst_closed_phase_lift_m, 300e-6);
}

TEST(EnvelopeTest, EverySettledCycleCountsNotOnlyTheLast) {
  // The dwell limit cycle of the issue: one bad cycle among good ones, the last one good.
  const EnvelopePoint p =
      SummarizeEnvelopePoint(Job(),
                             Ok({Cycle(11, 0.41, 0.10), Cycle(12, 1.48, 0.12, 10, 10, true),
                                 Cycle(13, 0.40, 0.3), Cycle(14, 0.39, 0.11)}),
                             Requirements{});
  EXPECT_TRUE(p.ran);
  EXPECT_EQ(p.settled_cycles, 4);
  EXPECT_EQ(p.cycles_passing, 3);
  EXPECT_EQ(p.cycles_within_tracking, 3);
  EXPECT_FALSE(p.WithinTracking());
  EXPECT_FALSE(p.Pass());
  EXPECT_NEAR(p.worst_max_abs_error_m, 1.48e-3, 1e-15);
  EXPECT_NEAR(p.mean_max_abs_error_m, (0.41 + 1.48 + 0.40 + 0.39) / 4 * 1e-3, 1e-15);
  EXPECT_EQ(p.worst_cycle, 13);  // counted from 1 (the stored "cycle" counts from 0)
  EXPECT_DOUBLE_EQ(p.worst_peak_crank_deg, 112.0);
  EXPECT_TRUE(p.worst_peak_flow_limited);
  EXPECT_EQ(p.Cause(), "flow-limited");
  EXPECT_DOUBLE_EQ(p.worst_seating_velocity_m_s, 0.3);
  EXPECT_EQ(p.worst_seating_cycle, 14);
  EXPECT_EQ(p.misses, (std::vector<std::string>{"tracking"}));
}

TEST(EnvelopeTest, PointMeetingEverythingPasses) {
  const EnvelopePoint p = SummarizeEnvelopePoint(
      Job(), Ok({Cycle(19, 0.41, 0.10, 10.2, 10.9), Cycle(20, 0.45, 0.12, 10.4, 10.6)}),
      Requirements{});
  EXPECT_TRUE(p.Pass());
  EXPECT_TRUE(p.WithinTracking());
  EXPECT_EQ(p.Cause(), "controller-limited");
  EXPECT_NEAR(p.worst_opening_duration_s, 10.4e-3, 1e-15);
  EXPECT_NEAR(p.worst_closing_duration_s, 10.9e-3, 1e-15);
}

TEST(EnvelopeTest, FailedAndMissingRunsNeverPass) {
  const JobRecord failed{"p", false, "plant diverged at t = 0.12 s", {}, {}};
  const EnvelopePoint f = SummarizeEnvelopePoint(Job(), failed, Requirements{});
  EXPECT_FALSE(f.ran);
  EXPECT_FALSE(f.Pass());
  EXPECT_EQ(f.Cause(), "failed: plant diverged at t = 0.12 s");
  EXPECT_FALSE(SummarizeEnvelopePoint(Job(), std::nullopt, Requirements{}).Pass());
}

TEST(EnvelopeTest, ReportCountsWorstPointsAndFiles) {
  EnvelopeReport r;
  r.config = "c.yaml";
  r.grid = "small";
  r.cycles = 3;
  r.settled_cycles = 2;
  const Requirements req;
  r.points.push_back(SummarizeEnvelopePoint(Job({8.5, 900, 0, 22}),
                                            Ok({Cycle(2, 0.3, 0.1), Cycle(3, 0.35, 0.2)}), req));
  r.points.push_back(SummarizeEnvelopePoint(Job({17, 400, 2.8, 28}),
                                            Ok({Cycle(2, 0.9, 0.6), Cycle(3, 0.8, 0.1)}), req));
  r.points.push_back(SummarizeEnvelopePoint(Job({17, 900, 2.8, 22}),
                                            Ok({Cycle(2, 0.45, 0.7), Cycle(3, 0.4, 0.1)}), req));
  EXPECT_EQ(r.CountWithinTracking(), 2);
  EXPECT_EQ(r.CountPassing(), 1);
  EXPECT_EQ(r.CountFailedRuns(), 0);
  EXPECT_EQ(r.CountSeated(), 3);
  EXPECT_EQ(r.WorstErrorPoint(), 1);
  EXPECT_EQ(r.WorstSeatingPoint(), 2);

  const std::string table = EnvelopeTable(r);
  EXPECT_NE(table.find("within +-0.5 mm on every settled cycle: 2 of 3 points (67 %)"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("worst point: 17 mm, 400 rpm, dp_evo 2.8 MPa, 28 MPa: 0.900 mm in cycle 3"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("worst seating: 17 mm, 900 rpm, dp_evo 2.8 MPa, 22 MPa: 0.700 m/s"),
            std::string::npos)
      << table;
  EXPECT_NE(table.find("seated between events on every settled cycle: 3 of 3 points (everywhere)"),
            std::string::npos)
      << table;

  const nlohmann::json j = EnvelopeJson(r);
  EXPECT_EQ(j.at("summary").at("passing"), 1);
  EXPECT_EQ(j.at("points").size(), 3u);
  EXPECT_EQ(j.at("points")[1].at("misses"), (nlohmann::json{"tracking", "seating_velocity"}));

  const std::string csv =
      (std::filesystem::temp_directory_path() / "digihyd-envelope-test.csv").string();
  WriteEnvelopeCsv(r, csv);
  const CsvTable t = ReadCsvFile(csv);  // the strict reader takes it
  std::filesystem::remove(csv);
  ASSERT_EQ(t.rows.size(), 3u);
  EXPECT_EQ(t.metadata.at("grid"), "small");
  EXPECT_DOUBLE_EQ(t.rows[1][t.ColumnIndex("worst_max_abs_error_mm")], 0.9);
  EXPECT_DOUBLE_EQ(t.rows[0][t.ColumnIndex("pass")], 1.0);
  EXPECT_DOUBLE_EQ(t.rows[2][t.ColumnIndex("within_0p5_mm")], 1.0);
  EXPECT_DOUBLE_EQ(t.rows[2][t.ColumnIndex("pass")], 0.0);
}

}  // namespace
}  // namespace digihyd
