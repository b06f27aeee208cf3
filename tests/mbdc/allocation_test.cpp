// Step() of every controller allocates nothing (controllers.md: "the step allocates
// nothing"). This executable replaces the global operator new/delete with counting versions
// (core/allocation_counter.h), so it is kept apart from the other tests.

#include <memory>
#include <random>

#include <gtest/gtest.h>

#include "core/allocation_counter.h"
#include "mbdc/closed_phase.h"
#include "mbdc/computation_delay.h"
#include "mbdc/controller_config.h"
#include "mbdc/delay_compensation.h"
#include "mbdc/reference_generator.h"
#include "valvebank/bank_config.h"

namespace digihyd {
namespace {

void* volatile g_escape = nullptr;  // keeps the allocation below from being elided

TEST(AllocationCounterTest, CountsWhenEnabled) {
  allocation_count::Window c;
  auto p = std::make_unique<int>(3);
  g_escape = p.get();
  EXPECT_EQ(c.Stop(), 1);
}

// Drives `c` through whole cycles at 900 rpm with noisy measurements; returns the number of
// allocations inside Step().
long AllocationsInSteps(Controller& c, int steps, unsigned seed) {
  const ReferenceGenerator gen(LiftProfile::Polynomial(PolynomialProfileParams{}), {1e-3, 1.5e-3});
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.3e-3);
  std::uniform_real_distribution<double> pa(1e6, 20e6);
  Measurements m;
  m.p_supply_pa = 25e6;
  m.p_tank_pa = 0.3e6;
  ReferenceSample r;
  ValveCommand out;
  // Pre-draw everything outside the counted region.
  std::vector<Measurements> ms(steps);
  std::vector<ReferenceSample> rs(steps);
  for (int k = 0; k < steps; ++k) {
    m.time_s = k * 0.2e-3;
    m.crank_deg = 5400.0 * m.time_s;
    gen.Sample(m.crank_deg, 900.0, &r);
    m.position_m = std::max(0.0, r.target_m + noise(rng));
    m.p_a_pa = pa(rng);
    ms[k] = m;
    rs[k] = r;
  }
  allocation_count::Window counter;
  for (int k = 0; k < steps; ++k) c.Step(ms[k], rs[k], &out);
  return counter.Stop();
}

TEST(AllocationTest, PControllerStep) {
  PController c({80.0, 1.2});
  EXPECT_EQ(AllocationsInSteps(c, 4000, 1), 0);
}

TEST(AllocationTest, MbcStep) {
  MbcParams p;
  MbcController c(p);
  EXPECT_EQ(AllocationsInSteps(c, 4000, 2), 0);
  p.states = 50;
  MbcController c50(p);
  EXPECT_EQ(AllocationsInSteps(c50, 2000, 3), 0);
}

TEST(AllocationTest, MbdcStepInEveryModeWithFaultsAndTimingConstraints) {
  const ValveBanksConfig cfg = DefaultValveBanksConfig();
  const ValveBank supply(cfg.supply_bank), tank(cfg.tank_bank);
  for (MbdcSearch mode : {MbdcSearch::kExhaustive, MbdcSearch::kCrossFree, MbdcSearch::kSorted,
                          MbdcSearch::kNeighbourhood}) {
    for (double lead : {-1.0, 0.4e-3}) {
      MbdcParams p;
      p.search = mode;
      if (mode == MbdcSearch::kSorted) p.weights = {1.0, 1000.0, 0.0, 0.0};
      if (mode != MbdcSearch::kSorted) p.weights.pressure = 0.1;
      p.min_on_s = 0.6e-3;
      p.min_off_s = 0.4e-3;
      p.prediction_lead_s = lead;
      p.pressure_damping.gain_m_s_per_pa = 0.04e-6;  // the shipped 3+3 case's damping
      MbdcController c(p, supply, tank);
      EXPECT_EQ(AllocationsInSteps(c, 3000, 4), 0) << MbdcSearchName(mode);
      long n;
      {
        allocation_count::Window counter;
        c.SetValveFault(ValveEdge::kSupply, 1, ValveFault::kStuckClosed);
        c.SetValveFault(ValveEdge::kTank, 0, ValveFault::kDegraded, 0.5);
        n = counter.Stop();
      }
      EXPECT_EQ(n, 0) << "SetValveFault";
      EXPECT_EQ(AllocationsInSteps(c, 3000, 5), 0) << MbdcSearchName(mode) << " with faults";
      {
        allocation_count::Window counter;
        c.Reset();
        n = counter.Stop();
      }
      EXPECT_EQ(n, 0) << "Reset";
    }
  }
}

TEST(AllocationTest, FactoryControllersAndTheComputationDelay) {
  ControllerConfig cfg;
  cfg.computation_delay = true;
  const ValveBanksConfig banks = DefaultValveBanksConfig();
  const ValveBank supply(banks.supply_bank), tank(banks.tank_bank);
  ControllerContext ctx;
  ctx.supply_bank = &supply;
  ctx.tank_bank = &tank;
  for (ControllerKind kind :
       {ControllerKind::kP, ControllerKind::kMbc, ControllerKind::kMbdc, ControllerKind::kState}) {
    cfg.kind = kind;
    auto c = MakeController(cfg, ctx);
    EXPECT_EQ(AllocationsInSteps(*c, 2000, 6), 0) << ControllerKindName(kind);
  }
}

TEST(AllocationTest, IlcLayerStepAndBetweenCycleUpdate) {
  ControllerConfig cfg;
  cfg.ilc_enabled = true;
  cfg.ilc.q_filter_cutoff_harmonic = 20.0;
  cfg.ilc.segments = true;
  const ValveBanksConfig banks = DefaultValveBanksConfig();
  const ValveBank supply(banks.supply_bank), tank(banks.tank_bank);
  ControllerContext ctx;
  ctx.supply_bank = &supply;
  ctx.tank_bank = &tank;
  for (ControllerKind kind : {ControllerKind::kP, ControllerKind::kMbdc}) {
    cfg.kind = kind;
    auto c = MakeController(cfg, ctx);
    long n = 0;
    for (int cycle = 0; cycle < 4; ++cycle) {
      n += AllocationsInSteps(*c, 667, 10 + cycle);
      allocation_count::Window counter;
      c->EndCycle(cycle == 2);
      n += counter.Stop();
    }
    EXPECT_EQ(n, 0) << ControllerKindName(kind);
    allocation_count::Window counter;
    c->Reset();
    EXPECT_EQ(counter.Stop(), 0) << "Reset";
  }
}

TEST(AllocationTest, ClosedPhaseWrapperInEveryMode) {
  // Whole cycles (vent, pre-fill with the own valve model, tracking), banks and proportional.
  ClosedPhaseParams p;
  p.initial_crack_pressure_pa = 15e6;
  const ValveBanksConfig banks = DefaultValveBanksConfig();
  const ValveBank supply(banks.supply_bank), tank(banks.tank_bank);
  ClosedPhaseController b(p, std::make_unique<MbdcController>(MbdcParams{}, supply, tank), supply,
                          tank);
  EXPECT_EQ(AllocationsInSteps(b, 4000, 7), 0);
  long n;
  {
    allocation_count::Window counter;
    b.SetValveFault(true, 0, ValveFault::kStuckClosed, 1.0);
    b.Reset();
    n = counter.Stop();
  }
  EXPECT_EQ(n, 0) << "SetValveFault, Reset";
  EXPECT_EQ(AllocationsInSteps(b, 4000, 8), 0) << "with a fault";
  ClosedPhaseController m(p, std::make_unique<MbcController>(MbcParams{}));
  EXPECT_EQ(AllocationsInSteps(m, 4000, 9), 0);
}

TEST(AllocationTest, ReferenceAndDelayCompensationPerStepParts) {
  ReferenceGenerator gen(LiftProfile::Polynomial(PolynomialProfileParams{}), {1e-3, 2e-3});
  DelayCompensation dc(DelayCompensationParams{});
  FlankLagMeter meter(0.017, 0.5);
  ReferenceSample r;
  allocation_count::Window counter;
  for (int k = 0; k < 700; ++k) {
    const double t = k * 0.2e-3;
    gen.Sample(5400.0 * t, 900.0, &r);
    meter.Add(t, r.target_m, r.position_m);
  }
  dc.Update(meter.Lags());
  gen.SetAdvance(dc.Advance());
  meter.Restart();
  EXPECT_EQ(counter.Stop(), 0);
}

}  // namespace
}  // namespace digihyd
