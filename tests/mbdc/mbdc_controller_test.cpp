#include "mbdc/mbdc_controller.h"

#include <bit>
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "core/config.h"
#include "core/orifice.h"
#include "mbdc/valve_prediction.h"

namespace digihyd {
namespace {

ValveBank Bank(int n, double q1_lpm, CodingScheme scheme = CodingScheme::kBinary) {
  BankCoding c;
  c.scheme = scheme;
  c.count = n;
  c.first_rating_m3s = units::Lpm(q1_lpm);
  return ValveBank(MakeValveBankParams(c, OnOffValveParams{}));
}

struct Rig {
  ValveBank supply, tank;
  MbdcController controller;
  Rig(const MbdcParams& p, int n_p, int n_t)
      : supply(Bank(n_p, 2.5)), tank(Bank(n_t, 4.5)), controller(p, supply, tank) {}
};

// Random operating point: pressures with at least 1 MPa across each edge.
MbdcSearchInput RandomInput(std::mt19937& rng) {
  std::uniform_real_distribution<double> ps(20e6, 30e6), pt(0.1e6, 1.0e6), f(0.0, 1.0),
      v(-4.0, 4.0);
  MbdcSearchInput in;
  in.time_s = 0.0;
  in.p_supply_pa = ps(rng);
  in.p_tank_pa = pt(rng);
  in.p_a_pa = in.p_tank_pa + 1e6 + f(rng) * (in.p_supply_pa - in.p_tank_pa - 2e6);
  in.v_req_m_s = v(rng);
  in.v_ref_m_s = v(rng);
  return in;
}

// Exhaustive must be the true minimum of J (checked against Cost() code by code, with the
// documented tie-break), and the faster mode must pick the same code.
void CheckModeAgainstExhaustive(const MbdcParams& params, MbdcSearch mode, int trials,
                                unsigned seed) {
  std::mt19937 rng(seed);
  for (int n = 2; n <= 5; ++n) {
    Rig rig(params, n, n);
    MbdcController& c = rig.controller;
    std::uniform_int_distribution<std::uint32_t> code(0, (1u << n) - 1);
    for (int i = 0; i < trials; ++i) {
      c.SetSettledCode(code(rng), code(rng));
      const MbdcSearchInput in = RandomInput(rng);
      std::uint32_t ep, et, fp, ft;
      c.Search(in, MbdcSearch::kExhaustive, &ep, &et);
      ASSERT_EQ(c.last_evaluated_codes(), 1 << (2 * n));
      if (i < 20) {  // brute-force check of exhaustive itself (slow path)
        const double j_best = c.Cost(in, ep, et).total;
        for (std::uint32_t p = 0; p < (1u << n); ++p) {
          for (std::uint32_t t = 0; t < (1u << n); ++t) {
            ASSERT_LE(j_best, c.Cost(in, p, t).total);
          }
        }
      }
      c.Search(in, mode, &fp, &ft);
      ASSERT_EQ(fp, ep) << MbdcSearchName(mode) << " n=" << n << " trial " << i
                        << " v_req=" << in.v_req_m_s;
      ASSERT_EQ(ft, et) << MbdcSearchName(mode) << " n=" << n << " trial " << i;
    }
  }
}

TEST(MbdcSearchProperty, CrossFreeEqualsExhaustiveWhenCrossFlowWeightIsLarge) {
  MbdcParams p;
  p.weights.cross_flow = 1e6;
  CheckModeAgainstExhaustive(p, MbdcSearch::kCrossFree, 1500, 1);
  p.weights.pressure = 0.1;  // other terms active too
  p.weights.switching = 0.5;
  CheckModeAgainstExhaustive(p, MbdcSearch::kCrossFree, 500, 2);
}

TEST(MbdcSearchProperty, CrossFreeEvaluatesTwoPowersMinusOne) {
  Rig rig(MbdcParams{}, 4, 3);
  std::uint32_t p, t;
  rig.controller.Search(MbdcSearchInput{}, MbdcSearch::kCrossFree, &p, &t);
  EXPECT_EQ(rig.controller.last_evaluated_codes(), 16 + 8 - 1);
}

TEST(MbdcSearchProperty, SortedEqualsExhaustiveWithOnlyTheVelocityTerm) {
  MbdcParams p;
  p.search = MbdcSearch::kSorted;
  p.weights = {1.0, 0.0, 0.0, 0.0};
  CheckModeAgainstExhaustive(p, MbdcSearch::kSorted, 1500, 3);
}

TEST(MbdcSearchProperty, SortedCrossFreeEqualsExhaustiveWithVelocityAndLargeCrossFlow) {
  MbdcParams p;
  p.search = MbdcSearch::kSorted;
  p.weights = {1.0, 1e6, 0.0, 0.0};
  CheckModeAgainstExhaustive(p, MbdcSearch::kSorted, 1500, 4);
}

TEST(MbdcSearchProperty, FullNeighbourhoodEqualsExhaustive) {
  for (int n = 2; n <= 5; ++n) {
    MbdcParams p;
    p.weights.pressure = 0.2;
    p.hamming_distance = 2 * n;
    std::mt19937 rng(5 + n);
    Rig rig(p, n, n);
    std::uniform_int_distribution<std::uint32_t> code(0, (1u << n) - 1);
    for (int i = 0; i < 800; ++i) {
      rig.controller.SetSettledCode(code(rng), code(rng));
      const MbdcSearchInput in = RandomInput(rng);
      std::uint32_t ep, et, np, nt;
      rig.controller.Search(in, MbdcSearch::kExhaustive, &ep, &et);
      rig.controller.Search(in, MbdcSearch::kNeighbourhood, &np, &nt);
      ASSERT_EQ(rig.controller.last_evaluated_codes(), 1 << (2 * n));
      ASSERT_EQ(np, ep);
      ASSERT_EQ(nt, et);
    }
  }
}

TEST(MbdcSearchProperty, NeighbourhoodStaysWithinTheDistance) {
  MbdcParams p;
  p.hamming_distance = 1;
  Rig rig(p, 3, 3);
  std::mt19937 rng(9);
  for (int i = 0; i < 500; ++i) {
    const std::uint32_t pp = rng() & 7u, pt = rng() & 7u;
    rig.controller.SetSettledCode(pp, pt);
    std::uint32_t np, nt;
    rig.controller.Search(RandomInput(rng), MbdcSearch::kNeighbourhood, &np, &nt);
    ASSERT_LE(std::popcount(np ^ pp) + std::popcount(nt ^ pt), 1);
    ASSERT_EQ(rig.controller.last_evaluated_codes(), 1 + 6);
  }
}

// Physics of the choice: the chosen code's flow is the nearest the banks can give.
// Step() of an exhaustive controller (2+2 .. 4+4: the fused fill + search where the CPU has
// it) picks, step after step on random inputs with the dead-time compensation on, the code
// Search() of a copy taken before the step picks (Prepare() and the plain exhaustive kernel),
// also with pressures reversed across an edge (negative flows) and a degraded valve.
TEST(MbdcControllerTest, StepPicksTheCodeOfTheExhaustiveSearch) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> y(0.0, 0.017), e(-1e-3, 1e-3), v(-3.0, 3.0),
      ps(22e6, 28e6), pa(0.1e6, 27e6), pt(0.1e6, 0.6e6);
  std::uniform_int_distribution<int> phase(0, 3);
  for (int n = 2; n <= 4; ++n) {
    for (const bool degraded : {false, true}) {
      MbdcParams p;
      Rig rig(p, n, n);
      MbdcController& c = rig.controller;
      if (degraded) c.SetValveFault(ValveEdge::kTank, 1, ValveFault::kDegraded, 0.6);
      ValveCommand out;
      for (int k = 0; k < 1500; ++k) {
        Measurements m;
        m.time_s = k * p.period_s;
        m.rpm = 900.0;
        m.position_m = y(rng);
        m.p_supply_pa = ps(rng);
        m.p_a_pa = pa(rng);
        m.p_tank_pa = pt(rng);
        ReferenceSample r;
        r.position_m = m.position_m + e(rng);
        r.target_m = r.position_m;
        r.velocity_m_s = v(rng);
        r.phase = static_cast<ProfilePhase>(phase(rng));
        r.max_lift_m = 0.017;
        const MbdcController before = c;
        c.Step(m, r, &out);
        MbdcSearchInput in;
        in.time_s = m.time_s;
        in.v_req_m_s = c.last_velocity_request_m_s();
        in.v_ref_m_s = r.velocity_m_s;
        in.p_supply_pa = m.p_supply_pa;
        in.p_a_pa = m.p_a_pa;
        in.p_tank_pa = m.p_tank_pa;
        std::uint32_t sp = 0, st = 0;
        before.Search(in, MbdcSearch::kExhaustive, &sp, &st);
        ASSERT_EQ(out.supply_code, sp) << n << "+" << n << " step " << k;
        ASSERT_EQ(out.tank_code, st) << n << "+" << n << " step " << k;
        ASSERT_EQ(c.last_evaluated_codes(), 1 << (2 * n));
      }
    }
  }
}

TEST(MbdcControllerTest, ChosenFlowTracksTheRequestWithinHalfAStep) {
  MbdcParams p;
  Rig rig(p, 3, 3);
  const double area = p.area_a_m2;
  MbdcSearchInput in;
  in.p_supply_pa = 25e6;
  in.p_a_pa = 8e6;
  in.p_tank_pa = 0.3e6;
  const double g_p = OrificeG(17e6, p.transition_dp_pa);
  const double g_t = OrificeG(7.7e6, p.transition_dp_pa);
  const double k1_p = rig.supply.valve(0).NominalFlowCoefficient();
  const double k1_t = rig.tank.valve(0).NominalFlowCoefficient();
  double last_flow = -INFINITY;
  for (double v = -3.0; v <= 3.0; v += 0.01) {
    in.v_req_m_s = v;
    std::uint32_t cp, ct;
    rig.controller.Search(in, MbdcSearch::kExhaustive, &cp, &ct);
    ASSERT_TRUE(cp == 0 || ct == 0) << "cross-flow at v=" << v;
    const double q = rig.controller.PredictedFlow(in, cp, ct);
    ASSERT_GE(q, last_flow - 1e-12) << "flow not monotone in the request";
    last_flow = q;
    const double q_max = 7 * k1_p * g_p, q_min = -7 * k1_t * g_t;
    const double q_req = std::clamp(area * v, q_min, q_max);
    const double half_step = 0.5 * (q_req >= 0 ? k1_p * g_p : k1_t * g_t);
    // The switching weight may cost a little more than half a step.
    ASSERT_LE(std::abs(q - q_req), half_step * 1.05 + 1e-12) << "v=" << v;
  }
  in.v_req_m_s = 0.0;
  std::uint32_t cp, ct;
  rig.controller.Search(in, MbdcSearch::kExhaustive, &cp, &ct);
  EXPECT_EQ(cp, 0u);
  EXPECT_EQ(ct, 0u);
}

TEST(MbdcControllerTest, SwitchingWeightPrefersTheCurrentCodeOnNearTies) {
  MbdcParams p;
  p.weights.switching = 5.0;  // a switch costs like 0.22 m/s of velocity error
  Rig rig(p, 3, 3);
  MbdcSearchInput in;
  const double g_p = OrificeG(in.p_supply_pa - in.p_a_pa, p.transition_dp_pa);
  const double k1 = rig.supply.valve(0).NominalFlowCoefficient();
  // Request 3.4 units: nearest is 3 (0b011), but 0b011 is three switches away from 0b100
  // (4 units), so from 0b100 the controller stays there; from 0b011 it stays at 0b011.
  in.v_req_m_s = 3.4 * k1 * g_p / p.area_a_m2;
  rig.controller.SetSettledCode(0b100, 0);
  std::uint32_t cp, ct;
  rig.controller.Search(in, MbdcSearch::kExhaustive, &cp, &ct);
  EXPECT_EQ(cp, 0b100u);
  rig.controller.SetSettledCode(0b011, 0);
  rig.controller.Search(in, MbdcSearch::kExhaustive, &cp, &ct);
  EXPECT_EQ(cp, 0b011u);
}

TEST(MbdcControllerTest, StuckClosedValveIsNeverReliedOnAndOthersProduceTheFlow) {
  // Fibonacci 1, 2, 3: the 3-unit flow is valve 2 alone or valves 0 + 1.
  const ValveBank supply = Bank(3, 2.5, CodingScheme::kFibonacci);
  const ValveBank tank = Bank(3, 4.5);
  MbdcParams p;
  MbdcController c(p, supply, tank);
  MbdcSearchInput in;
  const double g_p = OrificeG(in.p_supply_pa - in.p_a_pa, p.transition_dp_pa);
  const double k1 = supply.valve(0).NominalFlowCoefficient();
  in.v_req_m_s = 3.0 * k1 * g_p / p.area_a_m2;
  std::uint32_t cp, ct;
  c.Search(in, MbdcSearch::kExhaustive, &cp, &ct);
  EXPECT_EQ(cp, 0b100u);  // fewest valves
  c.SetValveFault(ValveEdge::kSupply, 2, ValveFault::kStuckClosed);
  for (MbdcSearch mode :
       {MbdcSearch::kExhaustive, MbdcSearch::kCrossFree, MbdcSearch::kNeighbourhood}) {
    c.SetSettledCode(0, 0);
    c.Search(in, mode, &cp, &ct);
    EXPECT_EQ(cp, 0b011u) << MbdcSearchName(mode);
    EXPECT_NEAR(c.PredictedFlow(in, cp, ct), 3.0 * k1 * g_p, 1e-12 * k1 * g_p);
  }
  // Over a sweep of requests the stuck valve is never commanded.
  for (double v = 0.0; v < 4.0; v += 0.05) {
    in.v_req_m_s = v;
    c.Search(in, MbdcSearch::kExhaustive, &cp, &ct);
    ASSERT_EQ(cp & 0b100u, 0u);
  }
  // The faulty table: code 0b100 now carries no flow.
  EXPECT_EQ(c.table(ValveEdge::kSupply).KSum(0b100), 0.0);
  // Cleared: back to the healthy choice.
  c.SetValveFault(ValveEdge::kSupply, 2, ValveFault::kHealthy);
  in.v_req_m_s = 3.0 * k1 * g_p / p.area_a_m2;
  c.Search(in, MbdcSearch::kExhaustive, &cp, &ct);
  EXPECT_EQ(cp, 0b100u);
}

TEST(MbdcControllerTest, StuckOpenAndDegradedValvesEnterThePrediction) {
  Rig rig(MbdcParams{}, 3, 3);
  MbdcController& c = rig.controller;
  MbdcSearchInput in;
  const double g_t = OrificeG(in.p_a_pa - in.p_tank_pa, 0.05e6);
  const double k1_t = rig.tank.valve(0).NominalFlowCoefficient();
  c.SetValveFault(ValveEdge::kTank, 1, ValveFault::kStuckOpen);
  // With all commands closed the stuck-open tank valve still drains chamber A.
  EXPECT_NEAR(c.PredictedFlow(in, 0, 0), -2.0 * k1_t * g_t, 1e-12 * k1_t * g_t);
  std::uint32_t cp, ct;
  for (double v = -3.0; v < 3.0; v += 0.1) {
    in.v_req_m_s = v;
    c.Search(in, MbdcSearch::kExhaustive, &cp, &ct);
    ASSERT_EQ(ct & 0b010u, 0u);  // never commanded
  }
  c.SetValveFault(ValveEdge::kTank, 1, ValveFault::kHealthy);
  c.SetValveFault(ValveEdge::kSupply, 0, ValveFault::kDegraded, 0.5);
  const double g_p = OrificeG(in.p_supply_pa - in.p_a_pa, 0.05e6);
  const double k1_p = rig.supply.valve(0).NominalFlowCoefficient();
  EXPECT_NEAR(c.PredictedFlow(in, 0b001, 0), 0.5 * k1_p * g_p, 1e-12 * k1_p * g_p);
  EXPECT_THROW(c.SetValveFault(ValveEdge::kSupply, 7, ValveFault::kStuckClosed), std::out_of_range);
}

// Drives Step() with a random request sequence and records every command edge per valve.
TEST(MbdcControllerTest, MinimumOnAndOffTimesAreRespected) {
  MbdcParams p;
  p.min_on_s = 1.0e-3;
  p.min_off_s = 0.6e-3;
  p.start_boost_lift_m = 0.0;
  Rig rig(p, 3, 3);
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> v(-3.0, 3.0);
  std::array<double, 6> last_edge;
  last_edge.fill(-1.0);
  std::array<bool, 6> state{};
  int edges = 0;
  Measurements m;
  m.p_supply_pa = 25e6;
  m.p_a_pa = 8e6;
  m.p_tank_pa = 0.3e6;
  ReferenceSample r;
  r.phase = ProfilePhase::kDwell;
  for (int k = 0; k < 3000; ++k) {
    m.time_s = k * p.period_s;
    r.velocity_m_s = v(rng);  // white request: the search wants to switch all the time
    ValveCommand out;
    rig.controller.Step(m, r, &out);
    const std::uint32_t code = out.supply_code | (out.tank_code << 3);
    for (int i = 0; i < 6; ++i) {
      const bool open = (code >> i) & 1u;
      if (open != state[i]) {
        if (last_edge[i] >= 0.0) {
          const double held = m.time_s - last_edge[i];
          ASSERT_GE(held + 1e-12, state[i] ? p.min_on_s : p.min_off_s)
              << "valve " << i << " at t=" << m.time_s;
        }
        state[i] = open;
        last_edge[i] = m.time_s;
        ++edges;
      }
    }
  }
  EXPECT_GT(edges, 300);  // the constraint binds, not a controller that never switches
  // Without the constraint, the same requests make far more edges.
  MbdcParams free = p;
  free.min_on_s = free.min_off_s = 0.0;
  Rig rig_free(free, 3, 3);
  rng.seed(21);
  int free_edges = 0;
  std::uint32_t prev = 0;
  for (int k = 0; k < 3000; ++k) {
    m.time_s = k * p.period_s;
    r.velocity_m_s = v(rng);
    ValveCommand out;
    rig_free.controller.Step(m, r, &out);
    const std::uint32_t code = out.supply_code | (out.tank_code << 3);
    free_edges += std::popcount(code ^ prev);
    prev = code;
  }
  EXPECT_GT(free_edges, edges * 3 / 2);
}

TEST(MbdcControllerTest, ShortPredictionLeadSeesTheValveDelays) {
  // Valves: 0.5 ms delay + 0.5 ms linear transition each way.
  MbdcParams p;
  p.prediction_lead_s = 0.0;  // window [t, t + T]: inside the delay
  Rig rig(p, 3, 3);
  MbdcController& c = rig.controller;
  EXPECT_DOUBLE_EQ(c.prediction_lead_s(), 0.0);
  MbdcSearchInput in;
  const double g_p = OrificeG(in.p_supply_pa - in.p_a_pa, p.transition_dp_pa);
  const double k1 = rig.supply.valve(0).NominalFlowCoefficient();
  // A valve commanded now does not move within the next period ...
  EXPECT_NEAR(c.PredictedFlow(in, 0b001, 0), 0.0, 1e-15);
  // ... and one that has been open for long keeps flowing over it even if commanded off.
  c.SetSettledCode(0b001, 0);
  EXPECT_NEAR(c.PredictedFlow(in, 0, 0), k1 * g_p, 1e-12 * k1 * g_p);

  // Lead 0.6 ms: a fresh command is 20 % .. 60 % open over [0.6, 0.8] ms, mean 40 %.
  p.prediction_lead_s = 0.6e-3;
  Rig rig2(p, 3, 3);
  EXPECT_NEAR(rig2.controller.PredictedFlow(in, 0b001, 0), 0.4 * k1 * g_p, 1e-12 * k1 * g_p);
  // The model follows the controller's own commands: after Step() at t = 0, the valves it
  // opened are 60 % .. 100 % open over [0.8, 1.0] ms as seen from t = 0.2 ms (mean 80 %).
  Measurements m;
  m.p_supply_pa = in.p_supply_pa;
  m.p_a_pa = in.p_a_pa;
  m.p_tank_pa = in.p_tank_pa;
  ReferenceSample r;
  r.phase = ProfilePhase::kDwell;
  r.velocity_m_s = 2.0 * k1 * g_p / p.area_a_m2;
  ValveCommand out;
  rig2.controller.Step(m, r, &out);
  const std::uint32_t first = out.supply_code;
  ASSERT_NE(first, 0u);
  const double k_first = rig2.controller.table(ValveEdge::kSupply).KSum(first);
  in.time_s = 0.2e-3;
  EXPECT_NEAR(rig2.controller.PredictedFlow(in, first, 0), 0.8 * k_first * g_p,
              1e-9 * k_first * g_p);
  // The default lead is the full response (1 ms): the settled flow of the code.
  Rig rig3(MbdcParams{}, 3, 3);
  EXPECT_DOUBLE_EQ(rig3.controller.prediction_lead_s(), 1.0e-3);
  EXPECT_NEAR(rig3.controller.PredictedFlow(in, first, 0), k_first * g_p, 1e-12 * k_first * g_p);
}

TEST(MbdcControllerTest, StartBoostForcesTheStartVelocity) {
  MbdcParams p;
  p.request_lead_s = 0.0;  // plain request (dead-time compensation tested below)
  p.start_boost_lift_m = 1e-3;
  Rig rig(p, 3, 3);
  Measurements m;
  m.rpm = 820.0;
  m.p_supply_pa = 25e6;
  m.p_a_pa = 3e6;
  m.p_tank_pa = 0.3e6;
  ReferenceSample r;
  r.max_lift_m = 0.017;
  r.phase = ProfilePhase::kOpening;
  r.velocity_m_s = 0.05;
  ValveCommand out;
  rig.controller.Step(m, r, &out);
  EXPECT_TRUE(rig.controller.start_boost_active());
  EXPECT_DOUBLE_EQ(rig.controller.last_velocity_request_m_s(), 1.2);
  MbdcSearchInput in;
  in.p_supply_pa = m.p_supply_pa;
  in.p_a_pa = m.p_a_pa;
  in.p_tank_pa = m.p_tank_pa;
  const double v_out =
      rig.controller.PredictedFlow(in, out.supply_code, out.tank_code) / p.area_a_m2;
  const double lsb = rig.supply.valve(0).NominalFlowCoefficient() *
                     OrificeG(22e6, p.transition_dp_pa) / p.area_a_m2;
  EXPECT_NEAR(v_out, 1.2, 0.5 * lsb + 1e-9);
  // Past the threshold: back to the small feedforward request.
  m.position_m = 2e-3;
  r.position_m = 2e-3;
  rig.controller.Step(m, r, &out);
  EXPECT_FALSE(rig.controller.start_boost_active());
  EXPECT_NEAR(rig.controller.last_velocity_request_m_s(), 0.86 * 0.05, 1e-12);
}

TEST(MbdcControllerTest, DeadTimeCompensationRequestsForWhenTheCodeActs) {
  MbdcParams p;
  Rig rig(p, 3, 3);
  MbdcController& c = rig.controller;
  // Default: latency 0 + 0.5 ms delay + half of the 0.5 ms transition.
  ASSERT_DOUBLE_EQ(c.request_lead_s(), 0.75e-3);
  const double tau = 0.75e-3;
  Measurements m;
  m.rpm = 820.0;
  m.p_supply_pa = 25e6;
  m.p_a_pa = 8e6;
  m.p_tank_pa = 0.3e6;
  m.position_m = 0.010;
  ReferenceSample r;
  r.max_lift_m = 0.017;
  r.phase = ProfilePhase::kDwell;  // open gains: Kp 130, Kff 0.86
  r.position_m = 0.0102;
  r.velocity_m_s = 0.3;
  r.accel_m_s2 = -400.0;
  // Valve P1 has been open for long: it keeps passing K1 g(17 MPa) over [t, t + tau].
  c.SetSettledCode(0b001, 0);
  const double q =
      rig.supply.valve(0).NominalFlowCoefficient() * OrificeG(17e6, p.transition_dp_pa);
  const double y_hat = m.position_m + q * tau / p.area_a_m2;
  const double y_ref = r.position_m + tau * r.velocity_m_s + 0.5 * tau * tau * r.accel_m_s2;
  const double v_ref = r.velocity_m_s + tau * r.accel_m_s2;
  ValveCommand out;
  c.Step(m, r, &out);
  EXPECT_NEAR(c.last_velocity_request_m_s(), 0.86 * v_ref + 130.0 * (y_ref - y_hat), 1e-9);
  // Off: the plain request.
  p.request_lead_s = 0.0;
  Rig plain(p, 3, 3);
  plain.controller.SetSettledCode(0b001, 0);
  plain.controller.Step(m, r, &out);
  EXPECT_NEAR(plain.controller.last_velocity_request_m_s(),
              0.86 * 0.3 + 130.0 * (r.position_m - m.position_m), 1e-12);
}

TEST(MbdcControllerTest, PressureDampingTakesARisingChamberPressureOffTheRequest) {
  MbdcParams p;
  p.request_lead_s = 0.0;  // the plain request, to compare with
  Rig plain(p, 3, 3);
  p.pressure_damping.gain_m_s_per_pa = 0.05e-6;
  p.pressure_damping.time_constant_s = 2e-3;
  Rig damped(p, 3, 3);
  Measurements m;
  m.rpm = 820.0;
  m.p_supply_pa = 25e6;
  m.p_a_pa = 8e6;
  m.p_tank_pa = 0.3e6;
  m.position_m = 0.010;
  ReferenceSample r;
  r.max_lift_m = 0.017;
  r.phase = ProfilePhase::kDwell;
  r.position_m = 0.0105;
  ValveCommand out;
  // A steady pressure: the same request as without damping.
  for (int i = 0; i < 3; ++i, m.time_s += p.period_s) {
    plain.controller.Step(m, r, &out);
    damped.controller.Step(m, r, &out);
    EXPECT_DOUBLE_EQ(damped.controller.last_velocity_request_m_s(),
                     plain.controller.last_velocity_request_m_s());
  }
  // p_A jumps by 3 MPa (the mass is being accelerated): K_d (1 - T/tau) 3 MPa less flow asked.
  m.p_a_pa = 11e6;
  plain.controller.Step(m, r, &out);
  damped.controller.Step(m, r, &out);
  EXPECT_NEAR(damped.controller.last_velocity_request_m_s(),
              plain.controller.last_velocity_request_m_s() - 0.05 * 3.0 * (1.0 - 0.2 / 2.0), 1e-12);
  // Reset forgets the filter: the first step after it is undamped.
  damped.controller.Reset();
  plain.controller.Reset();
  m.p_a_pa = 5e6;
  plain.controller.Step(m, r, &out);
  damped.controller.Step(m, r, &out);
  EXPECT_DOUBLE_EQ(damped.controller.last_velocity_request_m_s(),
                   plain.controller.last_velocity_request_m_s());
}

TEST(MbdcControllerTest, RejectsBadParams) {
  const ValveBank s = Bank(3, 2.5), t = Bank(3, 4.5);
  auto with = [](auto f) {
    MbdcParams p;
    f(p);
    return p;
  };
  EXPECT_THROW(MbdcController(with([](auto& p) { p.weights.switching = -1; }), s, t), InputError);
  EXPECT_THROW(MbdcController(with([](auto& p) { p.weights = {0, 0, 0, 0}; }), s, t), InputError);
  EXPECT_THROW(MbdcController(with([](auto& p) { p.hamming_distance = 7; }), s, t), InputError);
  EXPECT_THROW(MbdcController(with([](auto& p) { p.search = MbdcSearch::kSorted; }), s, t),
               InputError);  // default switching weight > 0
  EXPECT_THROW(MbdcController(with([](auto& p) { p.period_s = 0; }), s, t), InputError);
  EXPECT_THROW(MbdcController(with([](auto& p) { p.min_on_s = -1e-3; }), s, t), InputError);
  EXPECT_THROW(
      MbdcController(with([](auto& p) { p.pressure_damping.gain_m_s_per_pa = -1e-8; }), s, t),
      InputError);
  EXPECT_THROW(
      MbdcController(with([](auto& p) { p.pressure_damping.time_constant_s = 0.0; }), s, t),
      InputError);
}

}  // namespace
}  // namespace digihyd

namespace digihyd {
namespace {

// Negative control for the property tests: when cross-flow is allowed (w_x = 0), exhaustive
// finds overlapping codes with a finer net flow, which the cross-flow-free set cannot match.
TEST(MbdcSearchProperty, CrossFreeDiffersWhenCrossFlowIsAllowed) {
  MbdcParams p;
  p.weights = {1.0, 0.0, 0.0, 0.0};
  Rig rig(p, 3, 3);
  std::mt19937 rng(17);
  int differ = 0, overlapping = 0;
  for (int i = 0; i < 500; ++i) {
    const MbdcSearchInput in = RandomInput(rng);
    std::uint32_t ep, et, cp, ct;
    rig.controller.Search(in, MbdcSearch::kExhaustive, &ep, &et);
    rig.controller.Search(in, MbdcSearch::kCrossFree, &cp, &ct);
    differ += (ep != cp || et != ct);
    overlapping += (ep != 0 && et != 0);
  }
  EXPECT_GT(differ, 50);
  EXPECT_GT(overlapping, 50);
}

}  // namespace
}  // namespace digihyd

namespace digihyd {
namespace {

// The same equivalences on the constrained path (some bits fixed): a stuck valve on each
// edge, and valves held by minimum on/off times after real Step() calls.
TEST(MbdcSearchProperty, ModesAgreeWithStuckValves) {
  std::mt19937 rng(31);
  for (int n = 3; n <= 5; ++n) {
    MbdcParams p;
    p.weights = {1.0, 1e6, 0.0, 0.0};
    p.hamming_distance = 2 * n;
    Rig rig(p, n, n);
    MbdcController& c = rig.controller;
    c.SetValveFault(ValveEdge::kSupply, 1, ValveFault::kStuckClosed);
    c.SetValveFault(ValveEdge::kTank, n - 1, ValveFault::kStuckClosed);
    std::uniform_int_distribution<std::uint32_t> code(0, (1u << n) - 1);
    for (int i = 0; i < 1000; ++i) {
      c.SetSettledCode(code(rng), code(rng));
      const MbdcSearchInput in = RandomInput(rng);
      std::uint32_t ep, et;
      c.Search(in, MbdcSearch::kExhaustive, &ep, &et);
      ASSERT_EQ(c.last_evaluated_codes(), 1 << (2 * n - 2));  // stuck bits held 0
      ASSERT_EQ(ep & 0b10u, 0u);
      ASSERT_EQ(et >> (n - 1), 0u);
      for (MbdcSearch mode :
           {MbdcSearch::kCrossFree, MbdcSearch::kSorted, MbdcSearch::kNeighbourhood}) {
        std::uint32_t fp, ft;
        c.Search(in, mode, &fp, &ft);
        ASSERT_EQ(fp, ep) << MbdcSearchName(mode) << " n=" << n << " trial " << i;
        ASSERT_EQ(ft, et) << MbdcSearchName(mode) << " n=" << n << " trial " << i;
      }
    }
  }
}

// Exact ties of J: with p_A = p_S every supply code passes nothing, and with the tank edge
// quantized by a Fibonacci bank several tank codes pass the same flow. The vector search
// (lanes of codes) and the code-by-code modes must break them alike (fewer open valves, then
// the lower combined code), with and without the pressure term.
TEST(MbdcSearchProperty, ModesBreakExactTiesAlike) {
  std::mt19937 rng(41);
  for (const double pressure_weight : {0.0, 0.3}) {
    for (int n = 2; n <= 5; ++n) {
      MbdcParams p;
      p.weights.pressure = pressure_weight;
      p.hamming_distance = 2 * n;
      const ValveBank supply = Bank(n, 2.5), tank = Bank(n, 4.5, CodingScheme::kFibonacci);
      MbdcController c(p, supply, tank);
      std::uniform_int_distribution<std::uint32_t> code(0, (1u << n) - 1);
      for (int i = 0; i < 300; ++i) {
        c.SetSettledCode(code(rng), code(rng));
        MbdcSearchInput in = RandomInput(rng);
        in.p_a_pa = in.p_supply_pa;  // g_P = 0: every supply code ties
        std::uint32_t ep, et, np, nt;
        c.Search(in, MbdcSearch::kExhaustive, &ep, &et);
        c.Search(in, MbdcSearch::kNeighbourhood, &np, &nt);
        ASSERT_EQ(np, ep) << "n=" << n << " trial " << i;
        ASSERT_EQ(nt, et) << "n=" << n << " trial " << i;
        // The chosen supply code is the one with the fewest open valves among the cheapest:
        // with nothing to gain from the supply edge, the fewest switches from the previous.
        const double j = c.Cost(in, ep, et).total;
        for (std::uint32_t q = 0; q < (1u << n); ++q) {
          const double jq = c.Cost(in, q, et).total;
          ASSERT_LE(j, jq);
          if (jq == j) {
            ASSERT_LE(std::popcount(ep), std::popcount(q));
          }
        }
      }
    }
  }
}

// The dead-time compensation's prediction of the flow already commanded, kept incrementally
// through steps, followed commands (the closed phase's vent and pre-fill), faults and resets, is
// the valve model's mean conductance of the controller's own bank states.
TEST(MbdcControllerTest, IssuedFlowFollowsTheOwnValveModel) {
  MbdcParams p;
  Rig rig(p, 3, 3);
  MbdcController& c = rig.controller;
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> y(0.0, 0.017), v(-3.0, 3.0), pa(2e6, 18e6);
  auto reference = [&](ValveEdge edge, double a, double b) {
    const ValveBank& bank = edge == ValveEdge::kSupply ? rig.supply : rig.tank;
    double k = 0.0;
    for (int i = 0; i < 3; ++i)
      k += MeanConductance(bank.valve(i), c.model_state(edge).valves[i], a, b);
    return k;
  };
  const double k_all = 7.0 * rig.tank.valve(0).NominalFlowCoefficient();
  ValveCommand out;
  for (int k = 0; k < 2000; ++k) {
    if (k == 700) c.SetValveFault(ValveEdge::kSupply, 1, ValveFault::kStuckOpen);
    if (k == 900) c.SetValveFault(ValveEdge::kTank, 2, ValveFault::kDegraded, 0.5);
    if (k == 1200) c.Reset();
    if (k == 1500) c.SetSettledCode(0b101, 0b010);
    Measurements m;
    m.time_s = k * p.period_s;
    m.position_m = y(rng);
    m.p_supply_pa = 25e6;
    m.p_a_pa = pa(rng);
    m.p_tank_pa = 0.3e6;
    ReferenceSample r;
    r.position_m = m.position_m + 1e-3 * v(rng);
    r.velocity_m_s = v(rng);
    r.phase = ProfilePhase::kOpening;
    if (k >= 300 && k < 600 && k % 3 != 0) {
      // Another controller's command, followed (FollowCommand once left the paths behind).
      ValveCommand applied;
      applied.supply_code = static_cast<std::uint32_t>(k * 5) & 7u;
      applied.tank_code = static_cast<std::uint32_t>(k * 3) & 7u;
      c.FollowCommand(m, r, applied);
    } else {
      c.Step(m, r, &out);
    }
    for (const ValveEdge edge : {ValveEdge::kSupply, ValveEdge::kTank}) {
      const double a = m.time_s + p.period_s, b = a + c.request_lead_s();
      ASSERT_NEAR(c.IssuedMeanConductance(edge, a, b), reference(edge, a, b), 1e-12 * k_all)
          << "step " << k;
    }
  }
}

TEST(MbdcSearchProperty, ExhaustiveIsOptimalOverTheCodesMinimumTimesAllow) {
  MbdcParams p;
  p.min_on_s = 0.8e-3;
  p.min_off_s = 0.6e-3;
  p.weights.pressure = 0.05;
  p.hamming_distance = 8;
  Rig rig(p, 4, 4);
  MbdcController& c = rig.controller;
  std::mt19937 rng(41);
  Measurements m;
  ReferenceSample r;
  r.phase = ProfilePhase::kDwell;
  int constrained = 0;
  for (int k = 0; k < 1500; ++k) {
    m.time_s = k * p.period_s;
    const MbdcSearchInput in0 = RandomInput(rng);
    m.p_supply_pa = in0.p_supply_pa;
    m.p_a_pa = in0.p_a_pa;
    m.p_tank_pa = in0.p_tank_pa;
    r.velocity_m_s = in0.v_req_m_s;
    ValveCommand out;
    c.Step(m, r, &out);
    // Next step's search from this (partly held) state.
    MbdcSearchInput in = RandomInput(rng);
    in.time_s = m.time_s + p.period_s;
    std::uint32_t ep, et, np, nt;
    c.Search(in, MbdcSearch::kExhaustive, &ep, &et);
    c.Search(in, MbdcSearch::kNeighbourhood, &np, &nt);
    ASSERT_EQ(np, ep) << "step " << k;
    ASSERT_EQ(nt, et) << "step " << k;
    // Brute force over every code that keeps the held valves as they are.
    auto allowed = [&](const ValveBankState& st, std::uint32_t code) {
      for (int i = 0; i < 4; ++i) {
        const OnOffValveState& v = st.valves[i];
        const double since = in.time_s - v.last_edge_s;
        const bool held = v.commanded_open ? since < p.min_on_s : since < p.min_off_s;
        if (held && (((code >> i) & 1u) != 0) != v.commanded_open) return false;
      }
      return true;
    };
    const double j_best = c.Cost(in, ep, et).total;
    ASSERT_TRUE(allowed(c.model_state(ValveEdge::kSupply), ep));
    ASSERT_TRUE(allowed(c.model_state(ValveEdge::kTank), et));
    int n_allowed = 0;
    for (std::uint32_t cp = 0; cp < 16; ++cp) {
      if (!allowed(c.model_state(ValveEdge::kSupply), cp)) continue;
      for (std::uint32_t ct = 0; ct < 16; ++ct) {
        if (!allowed(c.model_state(ValveEdge::kTank), ct)) continue;
        ++n_allowed;
        ASSERT_LE(j_best, c.Cost(in, cp, ct).total);
      }
    }
    ASSERT_EQ(c.last_evaluated_codes(), n_allowed);
    constrained += n_allowed < 256;
  }
  EXPECT_GT(constrained, 500);  // the holds were active in many steps
}

// Seat drain: in the closed period a lift inside the controller's dead band (request smaller
// than half the smallest tank step) is drained through the smallest tank state when the option
// is on, and left alone when it is off (the default).
TEST(MbdcControllerTest, SeatDrainOpensTheSmallestTankStateInTheClosedPeriod) {
  const ValveBank supply = Bank(3, 2.5);
  const ValveBank tank = Bank(3, 4.5);
  Measurements m;
  m.time_s = 0.05;
  m.position_m = 0.3e-3;  // hovering 0.3 mm above the seat
  m.p_supply_pa = 25e6;
  m.p_a_pa = 6e6;
  m.p_tank_pa = 0.2e6;
  ReferenceSample ref;  // closed period: reference and target at 0
  ref.phase = ProfilePhase::kClosed;
  ref.max_lift_m = 0.017;
  MbdcParams p;
  p.gain_rows = {{0.017, 900.0, {100.0, 100.0, 1.0, 1.0, 0.0}}};  // request -0.03 m/s: dead band
  p.request_lead_s = 0.0;
  ValveCommand out;
  MbdcController off(p, supply, tank);
  off.Step(m, ref, &out);
  EXPECT_EQ(out.tank_code, 0u);
  EXPECT_EQ(out.supply_code, 0u);
  p.seat_drain_lift_m = 0.05e-3;
  MbdcController on(p, supply, tank);
  on.Step(m, ref, &out);
  EXPECT_EQ(out.supply_code, 0u);
  EXPECT_EQ(out.tank_code, 0b001u);  // the smallest tank valve
  // On the seat (below the threshold) nothing is commanded.
  m.position_m = 0.02e-3;
  MbdcController seated(p, supply, tank);
  seated.Step(m, ref, &out);
  EXPECT_EQ(out.tank_code, 0u);
}

// Landing: late in the reference's closing, where the request is smaller than half the
// smallest tank step (the search would lock chamber A), the smallest tank state drains A when
// the option is on; above the landing lift, outside the closing, and with the option off (the
// default) the search's choice stands. The landing lift tapers to 0 over the configured speeds.
TEST(MbdcControllerTest, LandingKeepsTheSmallestTankStateOpenInTheClosingTail) {
  const ValveBank supply = Bank(3, 2.5);
  const ValveBank tank = Bank(3, 4.5);
  Measurements m;
  m.time_s = 0.05;
  m.rpm = 400.0;
  m.position_m = 0.5e-3;
  m.p_supply_pa = 25e6;
  m.p_a_pa = 6e6;
  m.p_tank_pa = 0.2e6;
  ReferenceSample ref;  // closing tail: 0.5 mm, coming down at 0.02 m/s
  ref.phase = ProfilePhase::kClosing;
  ref.position_m = 0.5e-3;
  ref.velocity_m_s = -0.02;
  ref.max_lift_m = 0.017;
  MbdcParams p;
  p.gain_rows = {{0.017, 400.0, {100.0, 100.0, 1.0, 1.0, 0.0}}};  // request -0.02 m/s
  p.request_lead_s = 0.0;
  ValveCommand out;
  auto run = [&](const MbdcParams& q, const Measurements& mm, const ReferenceSample& r) {
    MbdcController c(q, supply, tank);
    c.Step(mm, r, &out);
    return out.tank_code;
  };
  EXPECT_EQ(run(p, m, ref), 0u);  // off: chamber A locked
  EXPECT_EQ(out.supply_code, 0u);
  p.landing_lift_m = 1.0e-3;
  EXPECT_EQ(run(p, m, ref), 0b001u);  // the smallest tank valve
  EXPECT_EQ(out.supply_code, 0u);
  ReferenceSample high = ref;  // above the landing lift
  high.position_m = 1.5e-3;
  Measurements mh = m;
  mh.position_m = 1.5e-3;
  EXPECT_EQ(run(p, mh, high), 0u);
  ReferenceSample dwell = ref;  // not closing
  dwell.phase = ProfilePhase::kDwell;
  dwell.velocity_m_s = 0.0;
  EXPECT_EQ(run(p, m, dwell), 0u);
  // A request the search meets with a larger state is left alone.
  ReferenceSample fast = ref;
  fast.velocity_m_s = -0.8;
  EXPECT_GT(run(p, m, fast), 0b001u);
  // Taper: full up to 400 rpm, none from 800 rpm on, linear in between.
  p.landing_full_rpm = 400.0;
  p.landing_off_rpm = 800.0;
  const MbdcController taper(p, supply, tank);
  EXPECT_DOUBLE_EQ(taper.LandingLiftM(300.0), 1.0e-3);
  EXPECT_DOUBLE_EQ(taper.LandingLiftM(600.0), 0.5e-3);
  EXPECT_DOUBLE_EQ(taper.LandingLiftM(900.0), 0.0);
  Measurements m_fast_engine = m;
  m_fast_engine.rpm = 900.0;
  EXPECT_EQ(run(p, m_fast_engine, ref), 0u);
  EXPECT_EQ(run(p, m, ref), 0b001u);
}

}  // namespace
}  // namespace digihyd
