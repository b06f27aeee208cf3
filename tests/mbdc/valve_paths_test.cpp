#include "mbdc/valve_paths.h"

#include <random>
#include <utility>

#include <gtest/gtest.h>

#include "mbdc/valve_prediction.h"

namespace digihyd {
namespace {

// Three valves with different ratings and switching times (linear or smooth ramps).
ValveBank Bank(ValveRamp ramp) {
  ValveBankParams p;
  const double ratings_lpm[] = {2.5, 5.0, 10.0};
  const double delays_ms[] = {0.5, 0.3, 0.8};
  const double transitions_ms[] = {0.5, 0.9, 0.2};
  for (int i = 0; i < 3; ++i) {
    OnOffValveParams v;
    v.rating_m3s = units::Lpm(ratings_lpm[i]);
    v.delay_on_s = delays_ms[i] * 1e-3;
    v.delay_off_s = 0.7 * delays_ms[i] * 1e-3;
    v.transition_on_s = transitions_ms[i] * 1e-3;
    v.transition_off_s = 1.3 * transitions_ms[i] * 1e-3;
    v.ramp = ramp;
    p.valves.push_back(v);
  }
  return ValveBank(p);
}

double Reference(const ValveBank& bank, const ValveBankState& s, double a, double b) {
  double k = 0.0;
  for (int i = 0; i < bank.valve_count(); ++i)
    k += MeanConductance(bank.valve(i), s.valves[i], a, b);
  return k;
}

// Random codes at random times (pulses shorter than the delays, reversals mid-stroke, long
// rests) and now and then a fault: after every change the incrementally kept paths give the
// mean conductance that summing MeanConductance() over the valves gives, over windows that
// start before, inside and after the motions.
void CheckAgainstValvePrediction(ValveRamp ramp, double tolerance) {
  const ValveBank bank = Bank(ramp);
  const double k_all = bank.valve(0).NominalFlowCoefficient() +
                       bank.valve(1).NominalFlowCoefficient() +
                       bank.valve(2).NominalFlowCoefficient();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> step(0.05e-3, 1.5e-3), window(0.01e-3, 2e-3),
      offset(-1e-3, 2e-3), factor(0.2, 1.0);
  std::uniform_int_distribution<std::uint32_t> code(0, 7);
  std::uniform_int_distribution<int> valve(0, 2), kind(0, 30);
  ValveBankState state = bank.InitialState();
  BankOpeningPaths paths;
  paths.Rebuild(bank, state);
  double t = 0.0;
  int checks = 0;
  for (int k = 0; k < 3000; ++k) {
    t += step(rng);
    const int event = kind(rng);
    if (event == 0) {
      const ValveFault f[] = {ValveFault::kStuckClosed, ValveFault::kStuckOpen,
                              ValveFault::kDegraded, ValveFault::kHealthy};
      const int i = valve(rng);
      bank.SetFault(i, f[k % 4], factor(rng), t, &state);
      paths.Update(bank, state, 1u << i);
    } else {
      const std::uint32_t c = code(rng);
      const std::uint32_t changed = c ^ state.code;
      bank.ApplyCode(c, t, &state);
      paths.Update(bank, state, changed);
    }
    for (int w = 0; w < 4; ++w) {
      const double a = t + offset(rng), b = a + window(rng);
      ASSERT_NEAR(paths.Mean(bank, state, a, b), Reference(bank, state, a, b), tolerance * k_all)
          << "step " << k << " window [" << a << ", " << b << "]";
      ++checks;
    }
  }
  // Long after the last command every valve rests: the stored sum at rest.
  ASSERT_NEAR(paths.Mean(bank, state, t + 1.0, t + 1.001),
              Reference(bank, state, t + 1.0, t + 1.001), 1e-15 * k_all);
  EXPECT_EQ(checks, 12000);
}

TEST(BankOpeningPathsTest, LinearRampsEqualTheValvePredictionIncrementally) {
  CheckAgainstValvePrediction(ValveRamp::kLinear, 1e-12);
}

TEST(BankOpeningPathsTest, SmoothRampsFallBackToTheValvePrediction) {
  CheckAgainstValvePrediction(ValveRamp::kSmooth, 0.0);
}

TEST(BankOpeningPathsTest, RebuildMatchesIncrementalUpdates) {
  const ValveBank bank = Bank(ValveRamp::kLinear);
  ValveBankState state = bank.InitialState();
  BankOpeningPaths incremental, rebuilt;
  incremental.Rebuild(bank, state);
  const std::uint32_t codes[] = {5, 7, 2, 2, 0, 6, 1};
  double t = 0.0;
  for (const std::uint32_t c : codes) {
    t += 0.4e-3;
    const std::uint32_t changed = c ^ state.code;
    bank.ApplyCode(c, t, &state);
    incremental.Update(bank, state, changed);
    rebuilt.Rebuild(bank, state);
    for (double a = t - 1e-3; a < t + 3e-3; a += 0.25e-3) {
      EXPECT_EQ(incremental.Mean(bank, state, a, a + 0.5e-3),
                rebuilt.Mean(bank, state, a, a + 0.5e-3));
    }
  }
}

// Six valves (the wide pass of Mean: more than four valves): after random commands the mean
// conductance equals the valve prediction summed over the valves, for windows before, inside
// and after the motions.
TEST(BankOpeningPathsTest, SixValvesEqualTheValvePrediction) {
  ValveBankParams p;
  for (int i = 0; i < 6; ++i) {
    OnOffValveParams v;
    v.rating_m3s = units::Lpm(2.5 * (1 << i));
    v.delay_on_s = (0.3 + 0.1 * i) * 1e-3;
    v.delay_off_s = (0.6 - 0.05 * i) * 1e-3;
    v.transition_on_s = (0.2 + 0.15 * i) * 1e-3;
    v.transition_off_s = (0.9 - 0.1 * i) * 1e-3;
    p.valves.push_back(v);
  }
  const ValveBank bank(p);
  double k_all = 0.0;
  for (int i = 0; i < 6; ++i) k_all += bank.valve(i).NominalFlowCoefficient();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> step(0.05e-3, 1.5e-3), window(0.01e-3, 2e-3),
      offset(-1e-3, 2e-3);
  std::uniform_int_distribution<std::uint32_t> code(0, 63);
  ValveBankState state = bank.InitialState();
  BankOpeningPaths paths;
  paths.Rebuild(bank, state);
  double t = 0.0;
  for (int k = 0; k < 2000; ++k) {
    t += step(rng);
    paths.ApplyCode(bank, code(rng), t, &state);
    for (int w = 0; w < 3; ++w) {
      const double a = t + offset(rng), b = a + window(rng);
      ASSERT_NEAR(paths.Mean(bank, state, a, b), Reference(bank, state, a, b), 1e-12 * k_all)
          << "step " << k;
    }
  }
}

// Every field of the switching state bit-equal (the fault fields are set alike by the tests).
::testing::AssertionResult SameValveState(const OnOffValveState& a, const OnOffValveState& b) {
  if (a.commanded_open != b.commanded_open || a.motion_toward_open != b.motion_toward_open ||
      a.pending != b.pending || a.motion_start_s != b.motion_start_s ||
      a.motion_start_x != b.motion_start_x || a.pending_effective_s != b.pending_effective_s ||
      a.last_edge_s != b.last_edge_s || a.switch_count != b.switch_count) {
    return ::testing::AssertionFailure()
           << "commanded " << a.commanded_open << "/" << b.commanded_open << ", pending "
           << a.pending << "/" << b.pending << " at " << a.pending_effective_s << "/"
           << b.pending_effective_s << ", motion from " << a.motion_start_s << "/"
           << b.motion_start_s << " at x " << a.motion_start_x << "/" << b.motion_start_x
           << ", switches " << a.switch_count << "/" << b.switch_count;
  }
  return ::testing::AssertionSuccess();
}

// ApplyCode (the command and the path in one pass, the controller's step) leaves the valve
// states and paths bit-equal to commanding every changed valve and then Update(), for random
// codes at random times (pulses shorter than the delays, reversals mid-stroke) with faults
// (stuck valves take the reference path inside ApplyCode, degraded ones the inline one).
void CheckApplyCode(ValveRamp ramp) {
  const ValveBank bank = Bank(ramp);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> step(0.05e-3, 1.5e-3), offset(-1e-3, 2e-3),
      factor(0.2, 1.0);
  std::uniform_int_distribution<std::uint32_t> code(0, 7);
  std::uniform_int_distribution<int> valve(0, 2), kind(0, 40);
  ValveBankState ref_state = bank.InitialState(), state = ref_state;
  BankOpeningPaths ref_paths, paths;
  ref_paths.Rebuild(bank, ref_state);
  paths.Rebuild(bank, state);
  double t = 0.0;
  for (int k = 0; k < 4000; ++k) {
    t += step(rng);
    if (kind(rng) == 0) {
      const ValveFault f[] = {ValveFault::kStuckClosed, ValveFault::kStuckOpen,
                              ValveFault::kDegraded, ValveFault::kHealthy};
      const int i = valve(rng);
      const double fac = factor(rng);
      bank.SetFault(i, f[k % 4], fac, t, &ref_state);
      bank.SetFault(i, f[k % 4], fac, t, &state);
      ref_paths.Rebuild(bank, ref_state);
      paths.Rebuild(bank, state);
    }
    const std::uint32_t c = code(rng);
    const std::uint32_t changed = c ^ ref_state.code;
    for (int i = 0; i < 3; ++i) {
      if ((changed >> i) & 1u) bank.valve(i).Command(((c >> i) & 1u) != 0, t, &ref_state.valves[i]);
    }
    ref_state.code = c;
    ref_paths.Update(bank, ref_state, changed);
    paths.ApplyCode(bank, c, t, &state);
    ASSERT_EQ(state.code, ref_state.code);
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(SameValveState(state.valves[i], ref_state.valves[i]))
          << "step " << k << " valve " << i;
    }
    for (int w = 0; w < 3; ++w) {
      const double a = t + offset(rng), b = a + 0.7e-3;
      ASSERT_EQ(paths.Mean(bank, state, a, b), ref_paths.Mean(bank, ref_state, a, b))
          << "step " << k;
    }
  }
}

TEST(BankOpeningPathsTest, ApplyCodeEqualsCommandThenUpdateLinear) {
  CheckApplyCode(ValveRamp::kLinear);
}

TEST(BankOpeningPathsTest, ApplyCodeEqualsCommandThenUpdateSmooth) {
  CheckApplyCode(ValveRamp::kSmooth);
}

// ApplyCodes (both edges in one pass, the controller's step) leaves both edges' states and
// paths bit-equal to one ApplyCode per edge: random codes at random times, a supply bank of
// three valves with linear ramps and now and then a fault, a tank bank of six.
TEST(BankOpeningPathsTest, ApplyCodesEqualsOneApplyCodePerEdge) {
  const ValveBank supply = Bank(ValveRamp::kLinear);
  ValveBankParams tp;
  for (int i = 0; i < 6; ++i) {
    OnOffValveParams v;
    v.rating_m3s = units::Lpm(4.5 * (1 << i));
    v.delay_on_s = (0.3 + 0.1 * i) * 1e-3;
    v.transition_on_s = (0.2 + 0.15 * i) * 1e-3;
    tp.valves.push_back(v);
  }
  const ValveBank tank(tp);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> step(0.05e-3, 1.5e-3), offset(-1e-3, 2e-3);
  std::uniform_int_distribution<std::uint32_t> code_p(0, 7), code_t(0, 63);
  std::uniform_int_distribution<int> valve(0, 2), kind(0, 40);
  ValveBankState ref_p = supply.InitialState(), ref_t = tank.InitialState();
  ValveBankState st_p = ref_p, st_t = ref_t;
  BankOpeningPaths ref_paths_p, ref_paths_t, paths_p, paths_t;
  ref_paths_p.Rebuild(supply, ref_p);
  ref_paths_t.Rebuild(tank, ref_t);
  paths_p.Rebuild(supply, st_p);
  paths_t.Rebuild(tank, st_t);
  double t = 0.0;
  int changed_both = 0;
  for (int k = 0; k < 4000; ++k) {
    t += step(rng);
    if (kind(rng) == 0) {
      const ValveFault f[] = {ValveFault::kStuckClosed, ValveFault::kDegraded,
                              ValveFault::kHealthy};
      const int i = valve(rng);
      supply.SetFault(i, f[k % 3], 0.5, t, &ref_p);
      supply.SetFault(i, f[k % 3], 0.5, t, &st_p);
      ref_paths_p.Rebuild(supply, ref_p);
      paths_p.Rebuild(supply, st_p);
    }
    const std::uint32_t cp = code_p(rng), ct = code_t(rng);
    changed_both += (cp != ref_p.code && ct != ref_t.code) ? 1 : 0;
    ref_paths_p.ApplyCode(supply, cp, t, &ref_p);
    ref_paths_t.ApplyCode(tank, ct, t, &ref_t);
    BankOpeningPaths::ApplyCodes(supply, cp, &st_p, &paths_p, tank, ct, &st_t, &paths_t, t);
    ASSERT_EQ(st_p.code, ref_p.code);
    ASSERT_EQ(st_t.code, ref_t.code);
    for (const auto& [a, b] : {std::pair{&st_p, &ref_p}, std::pair{&st_t, &ref_t}}) {
      for (std::size_t i = 0; i < a->valves.size(); ++i) {
        ASSERT_TRUE(SameValveState(a->valves[i], b->valves[i])) << "step " << k << " valve " << i;
      }
    }
    const double a = t + offset(rng), b = a + 0.7e-3;
    ASSERT_EQ(paths_p.Mean(supply, st_p, a, b), ref_paths_p.Mean(supply, ref_p, a, b)) << k;
    ASSERT_EQ(paths_t.Mean(tank, st_t, a, b), ref_paths_t.Mean(tank, ref_t, a, b)) << k;
  }
  EXPECT_GT(changed_both, 2000);  // both edges changed in one call most of the time
}

}  // namespace
}  // namespace digihyd
