#include "calibration/fit_residual_model.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "plant/plant_params.h"

namespace digihyd::fit {
namespace {

FitModel Model2plus2() {
  ValveBanksConfig b = DefaultValveBanksConfig();
  b.supply_bank.valves.resize(2);
  b.tank_bank.valves.resize(2);
  FitModel m = FitModelFromConfig(PlantParams{}, b);
  for (auto* bank : {&m.supply_valves, &m.tank_valves}) {
    for (FitValveInitial& v : *bank) v.leakage_m3s_per_pa = 0.0;
  }
  return m;
}

// The edge flow is the plant's series solve (value), its derivatives those of the converged
// solution: Jets through SolveSeriesOrificePipe for k and dp, a central difference for dp_t.
TEST(FitResidualModelTest, EdgeFlowIsThePlantsSeriesSolveWithItsDerivatives) {
  const ModelConstants mc = MakeConstants(Model2plus2());
  ASSERT_TRUE(mc.use_line);
  using J = ceres::Jet<double, 3>;
  for (double dp : {-3e6, -0.02e6, 0.01e6, 0.3e6, 5e6, 20e6}) {
    const double k = 2.0 * FlowCoefficientFromRating(10.0 / 60000.0, 0.5e6), dpt = 0.05e6;
    const J q = EdgeFlow(J(k, 0), J(dp, 1), J(dpt, 2), mc);
    const SeriesFlow<J> ref = SolveSeriesOrificePipe(J(k, 0), J(dp, 1), dpt, mc.line);
    EXPECT_NEAR(q.a, ref.q.a, 1e-12 * std::abs(ref.q.a)) << dp;
    EXPECT_NEAR(q.v[0], ref.q.v[0], 1e-7 * std::abs(ref.q.v[0])) << dp;
    EXPECT_NEAR(q.v[1], ref.q.v[1], 1e-7 * std::abs(ref.q.v[1])) << dp;
    const double h = 1e-4 * dpt;
    const double fd = (SolveSeriesOrificePipe(k, dp, dpt + h, mc.line).q -
                       SolveSeriesOrificePipe(k, dp, dpt - h, mc.line).q) /
                      (2.0 * h);
    EXPECT_NEAR(q.v[2], fd, 1e-5 * std::abs(fd) + 1e-20) << dp;
  }
}

// A prepared log of n samples at 10 kHz with the given inputs (no glitches, all usable).
PreparedLog Inputs(std::size_t n, double (*y)(double), double p_supply, double p_tank) {
  PreparedLog log;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = 1e-4 * static_cast<double>(k);
    log.t.push_back(t);
    log.y2.push_back(y(t));
    log.ps2.push_back(p_supply);
    log.pt2.push_back(p_tank);
  }
  log.usable.assign(n, 1);
  log.edges.resize(4);
  log.initially_open.assign(4, false);
  return log;
}

std::vector<double> OutputErrorResiduals(const Segment& s, const ModelConstants& mc,
                                         std::vector<double> params, bool cubic = false) {
  ResidualContext context;
  context.cubic_position = cubic;
  OutputErrorCost cost{&s, &mc, &context};
  std::vector<const double*> blocks;
  for (double& p : params) blocks.push_back(&p);
  std::vector<double> r(s.end - s.begin - 1);
  cost(blocks.data(), r.data());
  return r;
}

// Every valve closed: p_A follows the compression by the piston alone,
//   p(t) = p0 - B ln(V(t)/V(0)),  V = V_A0 + A_A y.
TEST(FitResidualModelTest, ClosedChamberFollowsTheAnalyticCompression) {
  const FitModel model = Model2plus2();
  const ModelConstants mc = MakeConstants(model);
  const std::size_t n = 200;
  PreparedLog log = Inputs(
      n, [](double t) { return 0.004 - 0.1 * t; }, 25e6, 0.2e6);  // 4 mm, down at 0.1 m/s
  const double b = 1.3e9, v0 = model.dead_volume_a_m3, p0 = 5e6;
  for (std::size_t k = 0; k < n; ++k) {
    log.pa_meas.push_back(
        p0 - b * std::log((v0 + model.area_a_m2 * log.y2[k]) / (v0 + model.area_a_m2 * log.y2[0])));
  }
  Segment s;
  s.log = &log;
  s.begin = 0;
  s.end = n;
  s.substeps.assign(n - 1, 1);
  s.p_a0 = p0;
  const std::vector<double> r =
      OutputErrorResiduals(s, mc, {b / kPaPerSolverBulk, v0 / kM3PerSolverVolume, 0.05, 0.0});
  EXPECT_GT(log.pa_meas.back() - p0, 5e6);  // the compression is large
  for (double x : r) EXPECT_NEAR(x, 0.0, 1.0);
}

// One supply valve open throughout, actuator at rest: the window's p_A is the plant's
// dp/dt = B/V_A0 * Q(p_S - p_A) (orifice + line), integrated here by fine RK4 steps, with the
// substeps the fit assigns from the chamber's stiffness.
TEST(FitResidualModelTest, OpenValveFillsTheChamberAsThePlantsElementsSay) {
  const FitModel model = Model2plus2();
  const ModelConstants mc = MakeConstants(model);
  const std::size_t n = 60;
  PreparedLog log = Inputs(
      n, [](double) { return 0.0; }, 25e6, 0.2e6);
  log.initially_open[1] = true;  // P2
  log.pa2.assign(n, 1e6);
  log.pa_meas.assign(n, 0.0);
  const double settle_s = 6e-3;
  std::vector<PreparedLog> logs = {log};
  std::vector<Segment> windows = MakeSegments(logs, n, 8, settle_s, false);
  ASSERT_EQ(windows.size(), 1u);
  Segment& s = windows[0];
  ASSERT_EQ(s.tracks.size(), 1u);
  EXPECT_EQ(s.tracks[0].valve, 1);
  s.rating_block = {kGlobalBlocks};
  s.timing_block = {-1};
  ParameterStore store;
  store.bulk = {model.bulk_modulus_pa / kPaPerSolverBulk};
  store.dead_volume = model.dead_volume_a_m3 / kM3PerSolverVolume;
  store.dpt = model.transition_dp_pa / kPaPerSolverDpt;
  for (int v = 0; v < 4; ++v) {
    store.rating.push_back({v < 2 ? model.supply_valves[static_cast<std::size_t>(v)].rating_lpm
                                  : model.tank_valves[static_cast<std::size_t>(v - 2)].rating_lpm});
    store.timing.push_back({0.5, 0.5, 0.5, 0.5});
  }
  AssignSubsteps(mc, model, store, FitOptions{}, &windows);
  EXPECT_DOUBLE_EQ(s.p_a0, 1e6);
  const double k = store.rating[1][0] * mc.k_per_lpm[1];
  const double b = model.bulk_modulus_pa, v0 = model.dead_volume_a_m3, dpt = model.transition_dp_pa;
  // Reference: RK4 at 0.1 us on the plant's elements.
  std::vector<double> reference(n, 0.0);
  double p = 1e6;
  const double h = 1e-7;
  for (std::size_t i = 1; i < n; ++i) {
    for (int j = 0; j < 1000; ++j) {
      p = Rk4Step(0.0, h, p, [&](double, double pa) {
        return b / v0 * SolveSeriesOrificePipe(k, 25e6 - pa, dpt, mc.line).q;
      });
    }
    reference[i] = p;
  }
  const std::vector<double> r = OutputErrorResiduals(
      s, mc, {store.bulk[0], store.dead_volume, store.dpt, 0.0, store.rating[1][0]});
  // Residual = p_sim - 0: the simulated pressure itself.
  EXPECT_GT(reference[10] - 1e6, 5e6);
  for (std::size_t i = 1; i < n; ++i) {
    EXPECT_NEAR(r[i - 1], reference[i], 2e3 + 1e-4 * reference[i]) << i;
  }
  // A sensor lag of half a sample interval (0.05 ms) reads p_A half an interval late, linear
  // between the simulated samples: the rising pressure reads low until it settles at p_S.
  const std::vector<double> lagged = OutputErrorResiduals(
      s, mc, {store.bulk[0], store.dead_volume, store.dpt, 0.05, store.rating[1][0]});
  for (std::size_t i = 1; i < n; ++i) {
    const double previous = i == 1 ? s.p_a0 : r[i - 2];
    EXPECT_NEAR(lagged[i - 1], 0.5 * (r[i - 1] + previous), 1e-6 * r[i - 1]) << i;
    if (r[i - 1] - previous > 1e3) {
      EXPECT_LT(lagged[i - 1], r[i - 1]) << i;
    }
  }
}

// An accelerating piston (y quadratic in time) with every valve closed: p(t) = p0 - B ln(V/V0)
// is a function of y alone, so the linear position path is exact at the samples too; with a
// supply valve open the flow integrates along the path between samples, and the cubic path
// (exact for the quadratic) follows the fine reference more closely than the linear one.
TEST(FitResidualModelTest, CubicPositionFollowsAnAcceleratingPistonMoreClosely) {
  const FitModel model = Model2plus2();
  const ModelConstants mc = MakeConstants(model);
  const std::size_t n = 40;
  auto y_of = [](double t) { return 0.002 + 0.5 * 20.0 * t * t; };  // 20 m/s^2
  PreparedLog log = Inputs(
      n, [](double t) { return 0.002 + 0.5 * 20.0 * t * t; }, 25e6, 0.2e6);
  log.initially_open[1] = true;  // P2
  log.pa2.assign(n, 10e6);
  log.pa_meas.assign(n, 0.0);
  std::vector<PreparedLog> logs = {log};
  std::vector<Segment> windows = MakeSegments(logs, n, 8, 6e-3, false);
  ASSERT_EQ(windows.size(), 1u);
  Segment& s = windows[0];
  s.rating_block = {kGlobalBlocks};
  s.timing_block = {-1};
  s.substeps.assign(n - 1, 16);
  s.p_a0 = 10e6;
  const double b = model.bulk_modulus_pa, v0 = model.dead_volume_a_m3, a = model.area_a_m2;
  const double k = model.supply_valves[1].rating_lpm * mc.k_per_lpm[1];
  // Reference: RK4 at 0.1 us along the true path.
  std::vector<double> reference(n, 10e6);
  double p = 10e6;
  const double h = 1e-7;
  for (std::size_t i = 1; i < n; ++i) {
    for (int j = 0; j < 1000; ++j) {
      const double t0 = 1e-4 * static_cast<double>(i - 1) + h * j;
      p = Rk4Step(t0, h, p, [&](double t, double pa) {
        const double q = SolveSeriesOrificePipe(k, 25e6 - pa, model.transition_dp_pa, mc.line).q;
        return b / (v0 + a * y_of(t)) * (q - a * 20.0 * t);
      });
    }
    reference[i] = p;
  }
  const std::vector<double> params = {b / kPaPerSolverBulk, v0 / kM3PerSolverVolume,
                                      model.transition_dp_pa / kPaPerSolverDpt, 0.0,
                                      model.supply_valves[1].rating_lpm};
  const std::vector<double> linear = OutputErrorResiduals(s, mc, params, false);
  const std::vector<double> cubic = OutputErrorResiduals(s, mc, params, true);
  double worst_linear = 0.0, worst_cubic = 0.0;
  for (std::size_t i = 1; i < n; ++i) {
    worst_linear = std::max(worst_linear, std::abs(linear[i - 1] - reference[i]));
    worst_cubic = std::max(worst_cubic, std::abs(cubic[i - 1] - reference[i]));
  }
  std::printf("  accelerating piston: worst error linear %.1f Pa, cubic %.1f Pa\n", worst_linear,
              worst_cubic);
  EXPECT_LT(worst_cubic, 0.5 * worst_linear);
}

// Stage 1 on exact data: with the slope of the analytic compression the equation error is 0.
TEST(FitResidualModelTest, EquationErrorVanishesOnTheModelsOwnData) {
  const FitModel model = Model2plus2();
  const ModelConstants mc = MakeConstants(model);
  const std::size_t n = 50;
  PreparedLog log;
  const double b = 1.1e9, v0 = model.dead_volume_a_m3, a = model.area_a_m2, vel = 0.2;
  for (std::size_t k = 0; k < n; ++k) {
    const double t = 1e-4 * static_cast<double>(k), y = 0.002 + vel * t;
    log.t.push_back(t);
    log.y1.push_back(y);
    log.v1.push_back(vel);
    log.ps1.push_back(25e6);
    log.pt1.push_back(0.2e6);
    log.pa1.push_back(3e6);
    log.dpa1.push_back(-b * a * vel / (v0 + a * y));
  }
  log.usable.assign(n, 1);
  Segment s;
  s.log = &log;
  s.begin = 0;
  s.end = n;
  ResidualContext context;
  EquationErrorCost cost{&s, &mc, &context};
  std::vector<double> params = {b / kPaPerSolverBulk, v0 / kM3PerSolverVolume, 0.05, 0.0};
  const double* blocks[4] = {&params[0], &params[1], &params[2], &params[3]};
  std::vector<double> r(n);
  cost(blocks, r.data());
  for (double x : r) EXPECT_NEAR(x, 0.0, 1e-12 * a * vel);
}

// The cubic input between samples reproduces a quadratic exactly on an irregular grid (value
// and slope); without a neighbour the end slope is the secant's; asked for linear, the secant.
TEST(FitResidualModelTest, SampleCubicIsExactForAQuadraticAndLinearAtTheEdges) {
  auto y = [](double t) { return 1.0 + 2.0 * t - 3.0 * t * t; };  // quadratic: exact slopes
  const std::vector<double> t = {0.0, 0.1, 0.25, 0.3, 0.5};
  std::vector<double> x;
  for (double ti : t) x.push_back(y(ti));
  const SampleCubic c = SampleCubic::Between(t, x, 1, true);
  for (double f : {0.0, 0.3, 0.5, 1.0}) {
    const double ti = 0.1 + f * 0.15;
    EXPECT_NEAR(c.At(f), y(ti), 1e-12) << f;
    EXPECT_NEAR(c.SlopeAt(f) / 0.15, 2.0 - 6.0 * ti, 1e-9) << f;
  }
  const SampleCubic first = SampleCubic::Between(t, x, 0, true);  // no left neighbour
  EXPECT_NEAR(first.m0, x[1] - x[0], 1e-15);
  const SampleCubic lin = SampleCubic::Between(t, x, 1, false);
  EXPECT_NEAR(lin.At(0.5), 0.5 * (x[1] + x[2]), 1e-15);
  EXPECT_NEAR(lin.SlopeAt(0.3), x[2] - x[1], 1e-15);
}

TEST(FitResidualModelTest, ValveNamesAndConstants) {
  const ModelConstants mc = MakeConstants(Model2plus2());
  EXPECT_EQ(ValveName(mc, 0), "p1");
  EXPECT_EQ(ValveName(mc, 3), "t2");
  EXPECT_EQ(mc.valve_count, 4);
  EXPECT_NEAR(mc.k_per_lpm[0], 1e-3 / 60.0 / std::sqrt(0.5e6), 1e-18);
}

}  // namespace
}  // namespace digihyd::fit
