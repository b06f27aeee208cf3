#include "mbdc/ilc.h"

#include <cmath>
#include <memory>
#include <vector>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/units.h"
#include "mbdc/reference_generator.h"

namespace digihyd {
namespace {

// Records the reference it is asked to track; the "plant" below follows it.
class RecordingController final : public Controller {
 public:
  std::string_view Name() const override { return "rec"; }
  void Reset() override { last = {}; }
  void Step(const Measurements&, const ReferenceSample& ref, ValveCommand* out) override {
    last = ref;
    *out = {};
  }
  void FollowCommand(const Measurements&, const ReferenceSample&, const ValveCommand&) override {}
  ReferenceSample last;
};

// A loop with a first-order lag and a gain below one: y_{k+1} = y_k + a (g r_k - y_k), control
// step 0.2 ms at 900 rpm. Returns the error sum of every cycle (the ILC's own monitor).
std::vector<double> RunCycles(IlcController& ilc, RecordingController* inner, int cycles,
                              double gain = 0.85, double a = 0.25) {
  const ReferenceGenerator gen(LiftProfile::Polynomial(PolynomialProfileParams{}));
  const double dt = 0.2e-3, rate = 5400.0;
  const int steps = static_cast<int>(std::round(720.0 / rate / dt));
  double y = 0.0;
  std::vector<double> sums;
  for (int c = 0; c < cycles; ++c) {
    for (int k = 0; k < steps; ++k) {
      Measurements m;
      m.time_s = (c * steps + k) * dt;
      m.crank_deg = std::fmod(k * dt * rate, 720.0);
      m.position_m = y;
      ReferenceSample r;
      gen.Sample(m.crank_deg, 900.0, &r);
      ValveCommand out;
      ilc.Step(m, r, &out);
      y += a * (gain * inner->last.position_m - y);
    }
    ilc.EndCycle(false);
    sums.push_back(ilc.error_sum_m());
  }
  return sums;
}

IlcPoint DefaultPoint() { return IlcPoint{}; }

TEST(IlcTest, CorrectionInterpolatesTheGridAndItsDerivative) {
  IlcParams p;
  std::vector<double> init(360);
  for (int k = 0; k < 360; ++k) init[k] = 1e-3 * std::sin(2.0 * units::kPi * k / 90.0);
  IlcController ilc(p, DefaultPoint(), std::make_unique<RecordingController>(), init);
  double d, dd, d2;
  ilc.CorrectionAt(20.0, &d, &dd, &d2);
  EXPECT_DOUBLE_EQ(d, init[10]);
  // Between grid points: close to the sine and its slope (Catmull-Rom, 45 points per period).
  ilc.CorrectionAt(21.0, &d, &dd, &d2);
  const double w = 2.0 * units::kPi / 180.0;  // rad per degree
  EXPECT_NEAR(d, 1e-3 * std::sin(w * 21.0), 2e-6);
  EXPECT_NEAR(dd, 1e-3 * w * std::cos(w * 21.0), 2e-7);
  // Periodic across 720 -> 0.
  double d_end, dd_end, d2_end;
  ilc.CorrectionAt(719.0, &d_end, &dd_end, &d2_end);
  ilc.CorrectionAt(-1.0, &d, &dd, &d2);
  EXPECT_DOUBLE_EQ(d, d_end);
}

TEST(IlcTest, LearningDrivesTheErrorDownOnALaggingLoop) {
  IlcParams p;
  p.gain = 0.5;
  auto inner = std::make_unique<RecordingController>();
  RecordingController* rec = inner.get();
  IlcController ilc(p, DefaultPoint(), std::move(inner));
  const std::vector<double> sums = RunCycles(ilc, rec, 25);
  EXPECT_LT(sums.back(), 0.2 * sums.front());
  EXPECT_EQ(ilc.resets(), 0);
  // The correction is confined to the event window (110..370 deg, less the lead).
  for (int k = 0; k < 50; ++k) EXPECT_EQ(ilc.correction_m()[k], 0.0) << k;
  double peak = 0.0;
  for (double d : ilc.correction_m()) peak = std::max(peak, std::abs(d));
  EXPECT_GT(peak, 0.5e-3);
}

TEST(IlcTest, AggressiveGainDivergesWithoutSupervisionAndIsStoppedWithIt) {
  IlcParams p;
  p.gain = 2.6;               // |1 - q g| > 1: every update overshoots
  p.max_correction_m = 0.05;  // no clamp in the way
  p.supervision = false;
  auto a = std::make_unique<RecordingController>();
  RecordingController* ra = a.get();
  IlcController free_ilc(p, DefaultPoint(), std::move(a));
  const std::vector<double> free_sums = RunCycles(free_ilc, ra, 12);
  EXPECT_GT(free_sums.back(), 3.0 * free_sums.front());

  p.supervision = true;
  auto b = std::make_unique<RecordingController>();
  RecordingController* rb = b.get();
  IlcController sup(p, DefaultPoint(), std::move(b));
  const std::vector<double> sums = RunCycles(sup, rb, 12);
  EXPECT_TRUE(sup.stopped() || sup.resets() > 0);
  double worst = 0.0;
  for (double s : sums) worst = std::max(worst, s);
  EXPECT_LT(worst, 3.0 * sums.front());
  EXPECT_LT(sums.back(), 1.5 * sums.front());
}

TEST(IlcTest, KeepsGrowingErrorResetsToTheInitialReference) {
  // A loop whose gain flips sign makes every update worsen the error: supervision stops it,
  // and (frozen correction, error still growing as the loop degrades) resets it.
  IlcParams p;
  p.gain = 0.5;
  p.grow_cycles = 2;
  auto inner = std::make_unique<RecordingController>();
  RecordingController* rec = inner.get();
  IlcController ilc(p, DefaultPoint(), std::move(inner));
  RunCycles(ilc, rec, 3);
  for (double g : {0.7, 0.6, 0.5, 0.4, 0.3}) {
    RunCycles(ilc, rec, 1, g);
  }
  EXPECT_GE(ilc.resets(), 1);
}

TEST(IlcTest, PointsInsideTheToleranceAreFrozen) {
  IlcParams p;
  p.gain = 0.5;
  p.tolerance_m = 1.0;  // every error is inside
  auto inner = std::make_unique<RecordingController>();
  RecordingController* rec = inner.get();
  IlcController ilc(p, DefaultPoint(), std::move(inner));
  RunCycles(ilc, rec, 3);
  for (double d : ilc.correction_m()) EXPECT_EQ(d, 0.0);
}

TEST(IlcTest, QFilterSmoothsTheUpdateWithoutShiftingIt) {
  IlcParams p;
  p.gain = 0.5;
  p.q_filter_cutoff_harmonic = 0.0;
  auto a = std::make_unique<RecordingController>();
  RecordingController* ra = a.get();
  IlcController plain(p, DefaultPoint(), std::move(a));
  RunCycles(plain, ra, 1);
  p.q_filter_cutoff_harmonic = 10.0;
  auto b = std::make_unique<RecordingController>();
  RecordingController* rb = b.get();
  IlcController filtered(p, DefaultPoint(), std::move(b));
  RunCycles(filtered, rb, 1);
  // Zero phase: the filtered correction lines up best with the plain one unshifted.
  const std::vector<double>& pa = plain.correction_m();
  const std::vector<double>& fb = filtered.correction_m();
  int best_shift = 99;
  double best = -1.0;
  for (int shift = -4; shift <= 4; ++shift) {
    double c = 0.0;
    for (int k = 8; k + 8 < static_cast<int>(pa.size()); ++k) c += pa[k] * fb[k + shift];
    if (c > best) best = c, best_shift = shift;
  }
  EXPECT_EQ(best_shift, 0);
  // A unit-DC-gain low-pass: no higher peak, but not the same correction.
  double peak_plain = 0.0, peak_filtered = 0.0, diff = 0.0;
  for (std::size_t k = 0; k < pa.size(); ++k) {
    peak_plain = std::max(peak_plain, std::abs(pa[k]));
    peak_filtered = std::max(peak_filtered, std::abs(fb[k]));
    diff = std::max(diff, std::abs(pa[k] - fb[k]));
  }
  EXPECT_LE(peak_filtered, peak_plain * 1.001);
  EXPECT_GT(diff, 1e-3 * peak_plain);
}

TEST(IlcTest, SegmentModeStopsOnlyTheDivergingSegment) {
  IlcParams p;
  p.gain = 2.6;
  p.max_correction_m = 0.05;
  p.segments = true;
  auto inner = std::make_unique<RecordingController>();
  RecordingController* rec = inner.get();
  IlcController ilc(p, DefaultPoint(), std::move(inner));
  const std::vector<double> sums = RunCycles(ilc, rec, 12);
  EXPECT_LT(sums.back(), 2.0 * sums.front());
  // Lift (0) and close (2) see errors and are supervised on their own.
  EXPECT_TRUE(ilc.stopped(0) || ilc.stopped(2) || ilc.resets() > 0);
}

// A loop that tracks its reference one step late, plus a dwell offset that flips sign every
// cycle (a non-repeatable error, like the MBDC's switching pattern).
std::vector<double> DwellCorrectionAfter(bool repeatable, int cycles) {
  IlcParams p;
  p.gain = 0.5;
  p.supervision = false;
  p.repeatable_only = repeatable;
  auto inner = std::make_unique<RecordingController>();
  RecordingController* rec = inner.get();
  IlcController ilc(p, DefaultPoint(), std::move(inner));
  const ReferenceGenerator gen(LiftProfile::Polynomial(PolynomialProfileParams{}));
  const double dt = 0.2e-3, rate = 5400.0;
  const int steps = static_cast<int>(std::round(720.0 / rate / dt));
  double y = 0.0;
  for (int c = 0; c < cycles; ++c) {
    for (int k = 0; k < steps; ++k) {
      Measurements m;
      m.time_s = (c * steps + k) * dt;
      m.crank_deg = std::fmod(k * dt * rate, 720.0);
      const bool dwell = m.crank_deg > 200.0 && m.crank_deg < 280.0;
      m.position_m = y + (dwell ? (c % 2 == 0 ? 0.3e-3 : -0.3e-3) : 0.0);
      ReferenceSample r;
      gen.Sample(m.crank_deg, 900.0, &r);
      ValveCommand out;
      ilc.Step(m, r, &out);
      y = rec->last.position_m;
    }
    ilc.EndCycle(false);
  }
  return ilc.correction_m();
}

TEST(IlcTest, RepeatableModeLearnsOnlyWhatTheLastTwoCyclesAgreeOn) {
  // After one cycle there is nothing to compare with: no update.
  for (double d : DwellCorrectionAfter(true, 1)) EXPECT_EQ(d, 0.0);
  // The alternating dwell offset: the plain ILC learns each cycle's sign, the repeatable one
  // learns nothing there (grid points of 210..270 deg, the lead of 2 points in).
  const std::vector<double> plain = DwellCorrectionAfter(false, 5);
  const std::vector<double> rep = DwellCorrectionAfter(true, 5);
  double plain_peak = 0.0, rep_peak = 0.0;
  for (int k = 103; k < 133; ++k) {
    plain_peak = std::max(plain_peak, std::abs(plain[k]));
    rep_peak = std::max(rep_peak, std::abs(rep[k]));
  }
  EXPECT_GT(plain_peak, 0.05e-3);
  EXPECT_LT(rep_peak, 0.02e-3);
  // The repeatable lag error of the lift is still learned.
  double rep_lift = 0.0;
  for (int k = 55; k < 95; ++k) rep_lift = std::max(rep_lift, std::abs(rep[k]));
  EXPECT_GT(rep_lift, 0.05e-3);
}

TEST(IlcTest, RejectsBadParameters) {
  IlcParams p;
  p.grid_deg = 7.0;  // does not divide 720
  EXPECT_THROW(ValidateIlcParams(p), InputError);
  p = IlcParams{};
  p.gain = 0.0;
  EXPECT_THROW(ValidateIlcParams(p), InputError);
  p = IlcParams{};
  EXPECT_THROW(IlcController(p, DefaultPoint(), std::make_unique<RecordingController>(),
                             std::vector<double>(10, 0.0)),
               InputError);
}

}  // namespace
}  // namespace digihyd
