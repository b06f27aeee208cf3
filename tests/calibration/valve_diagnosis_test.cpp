#include "calibration/valve_diagnosis.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "calibration/rig_log_synthesis.h"
#include "core/units.h"
#include "independent_rig.h"

namespace digihyd {
namespace {

// Closed-loop tracking logs of `digihyd rig-log` (the default 3+3 bank) with a fault injected
// through the configuration's fault schedule; the diagnosis starts from the nominal bank.
RigLog TrackingLog(const ValveBanksConfig& banks, std::uint64_t seed, double duration_s) {
  RigLogSynthesisOptions o;
  o.duration_s = duration_s;
  o.excitation = RigExcitation::kTracking;
  o.seed = seed;
  return SynthesizeRigLog(PlantParams{}, banks, o).log;
}

DiagnosisReport Diagnose(const RigLog& log) {
  DiagnosisOptions o;
  o.fit.keep_residual_trace = false;
  return DiagnoseValves(FitModelFromConfig(PlantParams{}, DefaultValveBanksConfig()), log, o);
}

// Valve index 0..5 (P1..P3, T1..T3) with the expected verdict; every other valve healthy.
void ExpectOnly(const DiagnosisReport& r, int faulty, ValveHealth expected) {
  ASSERT_EQ(r.valves.size(), 6u);
  for (int i = 0; i < 6; ++i) {
    const ValveDiagnosis& d = r.valves[static_cast<std::size_t>(i)];
    EXPECT_EQ(ValveHealthName(d.health),
              std::string(ValveHealthName(i == faulty ? expected : ValveHealth::kHealthy)))
        << d.edge << d.index << ": " << d.reason;
  }
  std::fputs(DiagnosisTable(r).c_str(), stdout);
}

ValveBanksConfig WithFault(char edge, int valve, ValveFault kind, double factor = 1.0) {
  ValveBanksConfig b = DefaultValveBanksConfig();
  (edge == 'P' ? b.supply_bank : b.tank_bank)
      .scheduled_faults.push_back({valve - 1, kind, factor, 0.0});
  return b;
}

TEST(ValveDiagnosisTest, FindsAStuckClosedValveInAClosedLoopLog) {
  ExpectOnly(Diagnose(TrackingLog(WithFault('P', 2, ValveFault::kStuckClosed), 5, 0.3)), 1,
             ValveHealth::kStuckClosed);
}

TEST(ValveDiagnosisTest, FindsADegradedValveInAClosedLoopLog) {
  const DiagnosisReport r =
      Diagnose(TrackingLog(WithFault('T', 2, ValveFault::kDegraded, 0.5), 6, 0.3));
  ExpectOnly(r, 4, ValveHealth::kDegraded);
  EXPECT_NEAR(r.valves[4].fitted_rating_lpm, 4.5, 0.2);
}

TEST(ValveDiagnosisTest, FindsAStuckOpenSupplyValve) {
  ExpectOnly(Diagnose(TrackingLog(WithFault('P', 1, ValveFault::kStuckOpen), 7, 0.3)), 0,
             ValveHealth::kStuckOpen);
}

TEST(ValveDiagnosisTest, FindsAStuckOpenTankValve) {
  ExpectOnly(Diagnose(TrackingLog(WithFault('T', 1, ValveFault::kStuckOpen), 8, 0.3)), 3,
             ValveHealth::kStuckOpen);
}

// No false alarm over 20 seeds of a healthy closed-loop log (0.1 s each).
TEST(ValveDiagnosisTest, HealthyLogsGiveNoFalseAlarmOverTwentySeeds) {
  int alarms = 0;
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    const DiagnosisReport r = Diagnose(TrackingLog(DefaultValveBanksConfig(), 200 + seed, 0.1));
    if (r.AnyFault()) {
      ++alarms;
      std::fputs(DiagnosisTable(r).c_str(), stdout);
    }
  }
  EXPECT_EQ(alarms, 0);
}

// The independent rig (another plant than the fit's model): a stuck-closed and a degraded
// valve in its pulse-test log, and a healthy log without alarm.
RigLog IndependentLog(independent_rig::RigParams rig, std::uint64_t seed) {
  independent_rig::RigRun run;
  run.duration_s = 0.3;
  run.seed = seed;
  return ParseRigLog(independent_rig::ToCsv(independent_rig::Simulate(rig, run)), "rig.csv",
                     RigLogLayout{3, 3, false});
}

TEST(ValveDiagnosisTest, IndependentRigHealthyStuckClosedAndDegraded) {
  const independent_rig::RigParams healthy = independent_rig::NominalRig(3, 0.05, 31);
  ExpectOnly(Diagnose(IndependentLog(healthy, 31)), -1, ValveHealth::kHealthy);
  independent_rig::RigParams stuck = healthy;
  stuck.supply_valves[2].stuck_closed = true;
  ExpectOnly(Diagnose(IndependentLog(stuck, 32)), 2, ValveHealth::kStuckClosed);
  independent_rig::RigParams worn = healthy;
  worn.tank_valves[1].rating_lpm *= 0.6;
  ExpectOnly(Diagnose(IndependentLog(worn, 33)), 4, ValveHealth::kDegraded);
}

}  // namespace
}  // namespace digihyd
