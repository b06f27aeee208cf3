#include "sim/cycle_metrics.h"

#include <cmath>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

// A synthetic cycle: trapezoid target 0 -> 10 mm over [10, 20] ms, dwell to 30 ms, back to 0
// at 40 ms; the measurement lags by `lag` and the valve seats with a given velocity.
void FillCycle(CycleMetricsRecorder* rec, double lag, double seat_velocity) {
  const double dt = 1e-5;
  auto trap = [](double t) {
    if (t < 0.010) return 0.0;
    if (t < 0.020) return 0.010 * (t - 0.010) / 0.010;
    if (t < 0.030) return 0.010;
    if (t < 0.040) return 0.010 * (0.040 - t) / 0.010;
    return 0.0;
  };
  for (int i = 0; i <= 6000; ++i) {
    const double t = i * dt;
    CycleSample s;
    s.t_s = t;
    s.theta_deg = t * 5400.0;
    s.target_m = trap(t);
    s.position_m = trap(t - lag);
    s.valve_lift_m = s.position_m;
    // Valve-train velocity: slope of the lagged trapezoid; at the seat the given value.
    const double tl = t - lag;
    s.valve_velocity_m_s = (tl >= 0.030 && tl <= 0.0401) ? -seat_velocity : 0.0;
    s.valve_seated = s.valve_lift_m <= 0.0;
    s.yoke_contact = true;
    s.piston_curve_m = 0.05;
    rec->Add(s);
  }
}

TEST(CycleMetricsTest, TrapezoidWithLag) {
  CycleMetricsRecorder rec(CycleMetricsOptions{}, 7000);
  FillCycle(&rec, 1e-3, 1.0);
  CycleMetrics m;
  rec.Finish(3, 0.0, 0.0, &m);
  EXPECT_EQ(m.cycle, 3);
  // Peak error of a 1 ms lag on a 1 m/s ramp: 1 mm, on a flank.
  EXPECT_NEAR(m.max_abs_tracking_error_m, 1e-3, 2e-6);
  EXPECT_TRUE(m.peak_error_phase == "opening" || m.peak_error_phase == "closing");
  // 2 % -> 98 % of 10 mm on a 10 ms ramp: 9.6 ms, for target and measurement.
  EXPECT_NEAR(m.target_opening_duration_s, 9.6e-3, 1e-6);
  EXPECT_NEAR(m.opening_duration_s, 9.6e-3, 1e-6);
  EXPECT_NEAR(m.closing_duration_s, 9.6e-3, 1e-6);
  // Timing at 10 %: measured 1 ms late = 5.4 deg at 900 rpm.
  EXPECT_NEAR(m.opening_timing_error_deg, 5.4, 1e-3);
  EXPECT_NEAR(m.closing_timing_error_deg, 5.4, 1e-3);
  EXPECT_NEAR(m.opening_time_s, 0.011 + 1e-3, 1e-7);
  EXPECT_EQ(m.seat_impacts, 1);
  EXPECT_NEAR(m.seating_velocity_m_s, 1.0, 1e-9);
  EXPECT_EQ(m.contact_loss_count, 0);
  EXPECT_NEAR(m.min_piston_clearance_m, 0.04, 1e-9);
  // The recorder is empty for the next cycle.
  EXPECT_EQ(rec.size(), 0u);
}

// A valve falling onto its seat at 1.6 m/s under a constant 300 m/s^2 braking, sampled every
// 10 us; the seat contact removes 60 % of the speed before the sample after the onset. The
// seating speed is the one at the onset, not an interpolation into the damped contact.
TEST(CycleMetricsTest, SeatingSpeedIsTheSpeedAtTheOnset) {
  for (double phase : {0.1, 0.5, 0.9}) {  // where the onset falls between samples
    CycleMetricsRecorder rec(CycleMetricsOptions{}, 2000);
    const double v0 = 1.6, a = 300.0, dt = 1e-5;
    const double t_on = 5e-3 + phase * dt;  // onset time; lift(t) above the seat before it
    for (int i = 0; i < 1000; ++i) {
      const double t = i * dt;
      CycleSample s;
      s.t_s = t;
      s.theta_deg = t * 5400.0;
      const double tau = t_on - t;  // time left to the onset
      if (tau > 0.0) {
        s.valve_velocity_m_s = -(v0 + a * tau);  // faster before: it is braking
        s.valve_lift_m = v0 * tau + 0.5 * a * tau * tau;
      } else {
        s.valve_velocity_m_s = -0.4 * v0 * std::exp(-(t - t_on) / 2e-5);
        s.valve_lift_m = -1e-6 - 5e-6 * (t - t_on) / dt;
      }
      s.position_m = s.valve_lift_m;
      s.target_m = t < 4e-3 ? 5e-3 : 0.0;
      s.valve_seated = s.valve_lift_m <= 0.0;
      rec.Add(s);
    }
    CycleMetrics m;
    rec.Finish(0, 0.0, 0.0, &m);
    EXPECT_NEAR(m.seating_velocity_m_s, v0, 1e-3) << phase;
  }
}

TEST(CycleMetricsTest, NoLiftGivesNanTimings) {
  CycleMetricsRecorder rec(CycleMetricsOptions{}, 100);
  for (int i = 0; i < 100; ++i) {
    CycleSample s;
    s.t_s = i * 1e-4;
    rec.Add(s);
  }
  CycleMetrics m;
  rec.Finish(0, 0.0, 0.0, &m);
  EXPECT_TRUE(std::isnan(m.opening_duration_s));
  EXPECT_TRUE(std::isnan(m.seating_velocity_m_s));
  EXPECT_TRUE(std::isnan(m.max_abs_tracking_error_m));  // no event window
}

TEST(CycleMetricsTest, MeasuredNeverReachingFullLiftHasNoOpeningDuration) {
  CycleMetricsRecorder rec(CycleMetricsOptions{}, 7000);
  for (int i = 0; i <= 6000; ++i) {
    CycleSample s;
    s.t_s = i * 1e-5;
    const double t = s.t_s;
    s.target_m = (t > 0.01 && t < 0.04) ? 0.010 : 0.0;
    s.position_m = 0.9 * s.target_m;  // 90 % of the lift only
    s.valve_lift_m = s.position_m;
    s.valve_seated = s.valve_lift_m <= 0.0;
    rec.Add(s);
  }
  CycleMetrics m;
  rec.Finish(0, 0.0, 0.0, &m);
  EXPECT_TRUE(std::isnan(m.opening_duration_s));
  EXPECT_NEAR(m.max_abs_tracking_error_m, 1e-3, 1e-9);
}

TEST(CycleMetricsTest, ContactLossCountedWhileValveLifted) {
  CycleMetricsRecorder rec(CycleMetricsOptions{}, 1000);
  for (int i = 0; i < 1000; ++i) {
    CycleSample s;
    s.t_s = i * 1e-5;
    s.target_m = 0.005;
    s.position_m = 0.005;
    s.valve_lift_m = 0.005;
    s.valve_seated = false;
    s.yoke_contact = !(i >= 100 && i < 150) && !(i >= 500 && i < 520);
    rec.Add(s);
  }
  CycleMetrics m;
  rec.Finish(0, 0.0, 0.0, &m);
  EXPECT_EQ(m.contact_loss_count, 2);
  EXPECT_NEAR(m.contact_loss_duration_s, 70e-5, 1e-9);
}

}  // namespace
}  // namespace digihyd
