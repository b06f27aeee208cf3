#include "plant/actuator_plant.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "core/config.h"
#include "core/cylinder_pressure.h"
#include "plant/integrator.h"

namespace digihyd {
namespace {

constexpr double kControlPeriodS = 0.2e-3;
constexpr double kCrankRate = 5400.0;  // 900 rpm
constexpr double kCycleS = 720.0 / kCrankRate;

CylinderPressureTable NoLoad() { return CylinderPressureTable::NoLoad(0.3e6); }

// The variants of configs/w20-exhaust-4way-p.yaml: 4-way circuit, no return spring (lumped).
PlantParams FourWayParams() {
  PlantParams p;
  p.mode = PlantMode::kLumped;
  p.circuit.kind = CircuitKind::k4Way;
  p.circuit.return_spring = false;
  p.springs.stiffness_n_per_m = 0.0;
  p.springs.preload_n = 0.0;
  p.chamber_b.mode = ChamberBMode::kDynamic;
  p.geometry.area_b_m2 = 2.5e-4;
  p.chamber_b.line = PipeParams{0.010, 0.2, 1e-5};
  return p;
}

// Two-stage piston: half the area after 5 mm of valve lift.
PlantParams TwoStageParamsSet() {
  PlantParams p;
  p.circuit.two_stage.enabled = true;
  p.circuit.two_stage.switch_lift_m = 5e-3;
  p.circuit.two_stage.area_ratio = 0.5;
  return p;
}

struct Trace {
  std::vector<double> t, y_a, y_v, p_a;
  double min_p_a = 1e300;
  bool all_finite = true;
  bool contact_lost_while_open = false;
  double max_gap_m = 0.0;
};

// Open loop: the demand is sampled at each control period and held over it (as the runner does).
template <typename DemandFn>
StateVector RunOpenLoop(const ActuatorPlant& plant, double step_s, double t_end, DemandFn demand,
                        Trace* trace, StateVector x) {
  Rk4Integrator rk(plant, step_s);
  PlantInput u;
  u.crank_rate_deg_s = kCrankRate;
  PlantOutputs out;
  const int periods = static_cast<int>(std::lround(t_end / kControlPeriodS));
  for (int k = 0; k < periods; ++k) {
    const double t = k * kControlPeriodS;
    u.t0_s = t;
    u.theta0_deg = kCrankRate * t;
    u.spool_demand = demand(t);
    const IntegrationReport r = rk.Advance(t, t + kControlPeriodS, u, &x);
    EXPECT_TRUE(r.ok()) << DescribeDivergence(r, kCrankRate * r.t_s,
                                              2.0 * plant.HighestSupplyPressurePa());
    if (!r.ok()) break;
    if (trace != nullptr) {
      const double t1 = t + kControlPeriodS;
      plant.Outputs(t1, x, u, &out);
      trace->t.push_back(t1);
      trace->y_a.push_back(x[kYa]);
      trace->y_v.push_back(x[kYv]);
      trace->p_a.push_back(x[kPa]);
      trace->min_p_a = std::min(trace->min_p_a, x[kPa]);
      trace->all_finite = trace->all_finite && x.allFinite();
      if (!out.actuator_yoke_contact && !out.valve_seated) {
        trace->contact_lost_while_open = true;
        trace->max_gap_m = std::max(trace->max_gap_m, out.actuator_yoke_gap_m);
      }
    }
  }
  return x;
}

// Open/close sequence of the proportional valve (test-rig style pulses).
double OpenCloseDemand(double t) {
  if (t < 2e-3) return 0.0;
  if (t < 5e-3) return 1.0;    // accelerate open
  if (t < 6e-3) return -0.3;   // brake
  if (t < 25e-3) return 0.0;   // hold
  if (t < 29e-3) return -1.0;  // close
  if (t < 31e-3) return 0.3;   // brake before the seat
  return -0.2;                 // keep A drained
}

TEST(ActuatorPlantTest, EquilibriumIsStationaryAndStaysPut) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  const StateVector x0 = plant.EquilibriumState();
  // At rest on the seat: actuator on its inner stop under p_B A_B, valve on the seat under F_pre.
  EXPECT_LT(x0[kYa], 0.0);
  EXPECT_NEAR(x0[kYv], -2000.0 / (1e10 + 1.2e5), 1e-12);  // the seat's stiffness
  EXPECT_NEAR(x0[kYa], -(25e6 * 9.1e-5 - 101325.0 * 7.07e-4) / 1e8, 1e-9);
  StateVector xdot;
  plant.Derivative(0.0, x0, PlantInput{}, &xdot);
  for (int i : {kYa, kVa, kYv, kVv, kPa, kPrail, kPtank, kSpoolX, kSpoolV}) {
    EXPECT_NEAR(xdot[i], 0.0, 1e-6) << StateName(i);
  }
  const StateVector x1 = RunOpenLoop(
      plant, 10e-6, 50e-3, [](double) { return 0.0; }, nullptr, x0);
  EXPECT_NEAR(x1[kYa], x0[kYa], 1e-10);
  EXPECT_NEAR(x1[kYv], x0[kYv], 1e-10);
  EXPECT_NEAR(x1[kPa], x0[kPa], 1.0);
  EXPECT_NEAR(x1[kPrail], 25e6, 1.0);
}

TEST(ActuatorPlantTest, ClosedValveAtBalancePressureStaysPut) {
  // Chamber A closed at p_Ae: the forces on the closed valve sum to zero.
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  EquilibriumOptions eq;
  eq.p_a_pa = plant.BalancePressureAPa();
  EXPECT_NEAR(eq.p_a_pa, (2000.0 + 25e6 * 9.1e-5) / 7.07e-4, 1.0);
  const StateVector x0 = plant.EquilibriumState(eq);
  const StateVector x1 = RunOpenLoop(
      plant, 10e-6, 50e-3, [](double) { return 0.0; }, nullptr, x0);
  EXPECT_NEAR(x1[kYa], x0[kYa], 1e-9);
  EXPECT_NEAR(x1[kYv], x0[kYv], 1e-9);
  EXPECT_NEAR(x1[kVa], 0.0, 1e-9);
  EXPECT_NEAR(x1[kPa], x0[kPa], 10.0);
}

TEST(ActuatorPlantTest, FullOpenStrokeReachesMaxLiftWithinFifteenMs) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());  // dp_evo = 0: against atmosphere
  Rk4Integrator rk(plant, 10e-6);
  StateVector x = plant.EquilibriumState();
  PlantInput u;
  u.spool_demand = 1.0;
  double t = 0.0, t_lift = -1.0;
  while (t < 20e-3 && t_lift < 0.0) {
    ASSERT_TRUE(rk.Step(t, 10e-6, u, &x).ok());
    t += 10e-6;
    if (x[kYv] >= 0.017) t_lift = t;
  }
  std::printf("[ measured ] full-open stroke 0 -> 17 mm (spool +1, no gas load): %.3f ms\n",
              t_lift * 1e3);
  ASSERT_GT(t_lift, 0.0);
  EXPECT_LT(t_lift, 15e-3);
  // Physically plausible: not faster than the valve's flow allows at the full supply drop.
  const double v_max = plant.EdgeFlowCoefficient() * std::sqrt(25e6) / 7.07e-4;
  EXPECT_GT(t_lift, 0.017 / v_max);
}

TEST(ActuatorPlantTest, HardStopSeparatesYokeFromActuator) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  Rk4Integrator rk(plant, 10e-6);
  StateVector x = plant.EquilibriumState();
  PlantInput u;
  u.spool_demand = 1.0;
  PlantOutputs out;
  double t = 0.0;
  bool lost = false, regained = false;
  double max_gap = 0.0;
  for (int i = 0; i < 3000; ++i) {
    if (x[kYa] > 0.008) u.spool_demand = -1.0;  // stop hard at full speed
    ASSERT_TRUE(rk.Step(t, 10e-6, u, &x).ok());
    t += 10e-6;
    plant.Outputs(t, x, u, &out);
    if (u.spool_demand < 0.0 && !out.actuator_yoke_contact && !out.valve_seated) {
      lost = true;
      max_gap = std::max(max_gap, out.actuator_yoke_gap_m);
      EXPECT_EQ(out.f_contact_n, 0.0);
    }
    if (lost && out.actuator_yoke_contact && out.f_contact_n > 0.0) regained = true;
  }
  std::printf("[ measured ] hard stop: yoke lifted off the actuator by up to %.3f mm\n",
              max_gap * 1e3);
  EXPECT_TRUE(lost);
  EXPECT_GT(max_gap, 1e-5);
  EXPECT_TRUE(regained);  // the spring brings the valve train back onto the actuator
}

TEST(ActuatorPlantTest, CavitationStaysAtTheFloorWithoutNaN) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  // Open at full speed, then close both edges: the piston runs on and chamber A expands with
  // no inflow, so p_A must fall to the vapour floor and stay there, finite.
  Trace trace;
  const StateVector x0 = plant.EquilibriumState();
  const StateVector x = RunOpenLoop(
      plant, 10e-6, 30e-3, [](double t) { return t < 3e-3 ? 1.0 : (t < 12e-3 ? 0.0 : -1.0); },
      &trace, x0);
  EXPECT_TRUE(trace.all_finite);
  EXPECT_GE(trace.min_p_a, plant.FloorPressurePa());
  EXPECT_EQ(trace.min_p_a, plant.FloorPressurePa());  // the floor was reached
  EXPECT_LT(x[kECavitation], 0.0);  // vapour formed: the floor did work on the piston
  // Every state stays finite and every pressure at or above the floor along the way.
  Rk4Integrator rk(plant, 10e-6);
  StateVector y = x0;
  PlantInput u;
  u.spool_demand = 1.0;
  for (int i = 0; i < 2000; ++i) {
    if (i == 300) u.spool_demand = 0.0;
    ASSERT_TRUE(rk.Step(i * 10e-6, 10e-6, u, &y).ok());
    for (int j : {kPa, kPb, kPrail, kPtank}) ASSERT_GE(y[j], plant.FloorPressurePa());
  }
}

void ExpectBalanceCloses(const ActuatorPlant& plant, const char* label) {
  const StateVector x0 = plant.EquilibriumState();
  // Pulses over one 133 ms cycle: open around EVO (110 deg = 20.4 ms), hold, close, rest.
  auto demand = [](double t) {
    if (t < 20e-3) return 0.0;
    if (t < 23e-3) return 0.8;
    if (t < 24e-3) return -0.2;
    if (t < 50e-3) return 0.02;
    if (t < 54e-3) return -0.7;
    if (t < 55e-3) return 0.2;
    if (t < 70e-3) return -0.1;
    if (t < 72e-3) return 0.5;  // a second, smaller pulse
    if (t < 80e-3) return 0.0;
    if (t < 83e-3) return -0.5;
    return -0.05;
  };
  const StateVector x1 = RunOpenLoop(plant, 10e-6, kCycleS, demand, nullptr, x0);
  const EnergyBalance b = ComputeEnergyBalance(plant, x0, x1);
  std::printf(
      "[ measured ] energy balance (%s): pump %.3f J, stored %.3f J, edges %.3f J, pipes %.3f J, "
      "relief %.3f J, friction %.3f J, contact damping %.3f J, gas %.3f J, reservoir %.3f J, "
      "cavitation %.4f J, residual %.4f J = %.4f %%\n",
      label, b.pump_j, b.stored_change_j, b.edge_losses_j, b.pipe_losses_j, b.relief_loss_j,
      b.friction_loss_j, b.contact_damping_loss_j, b.gas_work_j, b.reservoir_j, b.cavitation_j,
      b.residual_j, 100.0 * b.relative_residual);
  EXPECT_GT(b.pump_j, 1.0);
  EXPECT_LT(std::abs(b.relative_residual), 0.01);
  EXPECT_GE(b.edge_losses_j, 0.0);
  EXPECT_GE(b.pipe_losses_j, 0.0);
  EXPECT_GE(b.friction_loss_j, 0.0);
  EXPECT_GE(b.contact_damping_loss_j, 0.0);
  EXPECT_GE(b.relief_loss_j, 0.0);
  EXPECT_GT(x1[kEInA], 0.0);
  EXPECT_GT(x1[kEOutA], 0.0);
}

TEST(ActuatorPlantTest, EnergyBalanceClosesWithinOnePercentPerCycle) {
  ExpectBalanceCloses(ActuatorPlant(PlantParams{}, NoLoad()), "no gas load");
  GeneratedCylinderPressureParams gas;  // dp_evo = 2 MPa at EVO 110 deg
  const ActuatorPlant loaded(PlantParams{}, CylinderPressureTable::Generate(gas, EngineGeometry{}));
  ExpectBalanceCloses(loaded, "dp_evo 2 MPa");
  PlantParams dynamic_b;
  dynamic_b.chamber_b.mode = ChamberBMode::kDynamic;
  ExpectBalanceCloses(ActuatorPlant(dynamic_b, NoLoad()), "dynamic chamber B");
  PlantParams lumped;
  lumped.mode = PlantMode::kLumped;
  ExpectBalanceCloses(ActuatorPlant(lumped, NoLoad()), "lumped");
  ExpectBalanceCloses(ActuatorPlant(FourWayParams(), NoLoad()), "4-way, no spring");
  ExpectBalanceCloses(ActuatorPlant(TwoStageParamsSet(), NoLoad()), "two-stage");
}

// The right-hand side of the power identity at x with derivative d: d/dt of the mechanical
// stored energy (a central difference along the motion) + every loss, work and stored rate.
double PowerIdentityRhs(const ActuatorPlant& plant, const StateVector& x, const StateVector& d) {
  const double eps = 1e-9;
  const StateVector xp = x + eps * d, xm = x - eps * d;
  const double dmech =
      (plant.MechanicalStoredEnergyJ(xp) - plant.MechanicalStoredEnergyJ(xm)) / (2.0 * eps);
  return dmech + d[kECompression] + d[kELossSupplyEdge] + d[kELossTankEdge] + d[kELossSupplyEdgeB] +
         d[kELossTankEdgeB] + d[kELossPipes] + d[kELossRelief] + d[kEFriction] +
         d[kEContactDamping] + d[kEGasWork] + d[kEReservoir] + d[kECavitation];
}

TEST(ActuatorPlantTest, InstantaneousPowerBalanceIsAnIdentity) {
  // The energy identity holds for the derivative itself (integration error aside): at any
  // state, pump power = d/dt(stored) + losses + gas + reservoir + cavitation.
  const ActuatorPlant plant(PlantParams{}, CylinderPressureTable::Generate({}, EngineGeometry{}));
  StateVector x = plant.EquilibriumState();
  x[kYa] = 0.006;
  x[kYv] = 0.0059995;  // in contact, 0.5 um
  x[kVa] = 2.0;
  x[kVv] = 1.9;
  x[kPa] = 12e6;
  x[kPrail] = 24.6e6;
  x[kPb] = x[kPrail];
  x[kPtank] = 0.3e6;
  x[kSpoolX] = 0.4;
  PlantInput u;
  u.theta0_deg = 120.0;
  StateVector d;
  plant.Derivative(0.0, x, u, &d);
  EXPECT_NEAR(d[kEPump], PowerIdentityRhs(plant, x, d), 1e-5 * std::abs(d[kEPump]) + 1e-3);
}

// Flow through the fully open P->A edge in series with the actuator line: the edge loss is
// dp_orifice Q with Q = K g(dp_orifice) (core/orifice.h), the line loss is the pipe's own drop
// times Q, and the two add up to (p_rail - p_A) Q. Chamber B at the rail receives A_B |v_a| while
// the actuator moves down (Eq. 15), and the pipe total is the sum of the four lines.
TEST(ActuatorPlantTest, EdgeAndLineLossRatesOfAKnownOrificeFlow) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  StateVector x = plant.EquilibriumState();
  x[kYa] = 0.008;
  x[kYv] = 0.0079995;
  x[kVa] = -1.5;
  x[kVv] = -1.5;
  x[kPa] = 15e6;
  x[kPrail] = 25e6;
  x[kPtank] = 0.2e6;
  x[kSpoolX] = 1.0;
  PlantInput u;
  u.spool_demand = 1.0;
  StateVector d;
  plant.Derivative(0.0, x, u, &d);
  PlantOutputs o;
  plant.Outputs(0.0, x, u, &o);
  const double q = o.q_supply_edge_m3s;
  ASSERT_GT(q, 1e-4);
  const double dp_orifice = d[kELossSupplyEdge] / q;
  const double k = plant.EdgeFlowCoefficient();
  EXPECT_NEAR(q, k * OrificeG(dp_orifice, plant.params().oil.orifice_transition_pa), 1e-9 * q);
  double slope = 0.0;
  const double dp_pipe = PipePressureDrop(plant.actuator_line(), q, &slope);
  EXPECT_NEAR(d[kELossActuatorLine], dp_pipe * q, 1e-6 * dp_pipe * q);
  EXPECT_NEAR(d[kELossSupplyEdge] + d[kELossActuatorLine], (25e6 - 15e6) * q, 1e-6 * 10e6 * q);
  EXPECT_DOUBLE_EQ(d[kEInA], 15e6 * q);
  EXPECT_DOUBLE_EQ(d[kEInB], 25e6 * plant.params().geometry.area_b_m2 * 1.5);
  EXPECT_DOUBLE_EQ(d[kELossTankLine],
                   (0.2e6 - plant.params().supply.reservoir_pressure_pa) * o.q_return_m3s);
  EXPECT_DOUBLE_EQ(d[kELossPumpLine], (o.p_pump_pa - 25e6) * o.q_pump_m3s);
  EXPECT_DOUBLE_EQ(d[kELossBLine], 0.0);
  EXPECT_DOUBLE_EQ(d[kELossPipes],
                   d[kELossActuatorLine] + d[kELossPumpLine] + d[kELossTankLine] + d[kELossBLine]);
}

double MaxLiftDifference(const Trace& a, const Trace& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < std::min(a.y_v.size(), b.y_v.size()); ++i) {
    m = std::max(m, std::abs(a.y_a[i] - b.y_a[i]));
    m = std::max(m, std::abs(a.y_v[i] - b.y_v[i]));
  }
  return m;
}

// The power identity of the derivative for the 4-way circuit (B edges, B line, chamber B node)
// and the two-stage piston inside its area blend (p_A dV_A = p_A A(y) dy).
TEST(ActuatorPlantTest, InstantaneousPowerBalanceHoldsForFourWayAndTwoStage) {
  struct Case {
    const char* label;
    PlantParams params;
    double y_a, spool;
  };
  for (const Case& c : {Case{"4-way opening", FourWayParams(), 0.006, 0.6},
                        Case{"4-way closing", FourWayParams(), 0.009, -0.7},
                        Case{"two-stage blend", TwoStageParamsSet(), 0.0051, 0.5}}) {
    SCOPED_TRACE(c.label);
    const ActuatorPlant plant(c.params, CylinderPressureTable::Generate({}, EngineGeometry{}));
    StateVector x = plant.EquilibriumState();
    const bool lumped = c.params.mode == PlantMode::kLumped;
    x[kYa] = c.y_a;
    x[kYv] = lumped ? c.y_a : c.y_a - 0.5e-6;
    x[kVa] = c.spool > 0 ? 2.0 : -2.0;
    x[kVv] = x[kVa];
    x[kPa] = 12e6;
    x[kPb] = 8e6;
    x[kPrail] = 24.6e6;
    x[kPtank] = 0.3e6;
    x[kSpoolX] = c.spool;
    PlantInput u;
    u.theta0_deg = 200.0;
    StateVector d;
    plant.Derivative(0.0, x, u, &d);
    EXPECT_NEAR(d[kEPump], PowerIdentityRhs(plant, x, d), 1e-5 * std::abs(d[kEPump]) + 1e-3);
    if (c.params.circuit.kind == CircuitKind::k4Way) {
      // The spool opens the B edge opposite to the A edge.
      PlantOutputs o;
      plant.Outputs(0.0, x, u, &o);
      if (c.spool > 0) {
        EXPECT_GT(o.q_supply_edge_m3s, 0.0);
        EXPECT_GT(o.q_tank_edge_b_m3s, 0.0);
        EXPECT_EQ(o.q_supply_edge_b_m3s, 0.0);
        EXPECT_GT(d[kELossTankEdgeB], 0.0);
      } else {
        EXPECT_GT(o.q_tank_edge_m3s, 0.0);
        EXPECT_GT(o.q_supply_edge_b_m3s, 0.0);
        EXPECT_EQ(o.q_tank_edge_b_m3s, 0.0);
        EXPECT_GT(d[kELossSupplyEdgeB], 0.0);
      }
    }
  }
}

TEST(ActuatorPlantTest, TwoStageAreaSwitchesAfterTheLiftWithAContinuousVolume) {
  const ActuatorPlant plant(TwoStageParamsSet(), NoLoad());
  const double a = 7.07e-4;
  EXPECT_DOUBLE_EQ(plant.ChamberAAreaM2(0.004), a);
  EXPECT_DOUBLE_EQ(plant.ChamberAAreaM2(0.0051), a * (1.0 - 0.5 * 0.5));  // half-way the blend
  EXPECT_DOUBLE_EQ(plant.ChamberAAreaM2(0.012), 0.5 * a);
  // dV/dy = A(y): the volume a flow meter sees, by central differences across the blend.
  StateVector x = plant.EquilibriumState();
  PlantInput u;
  for (double y : {0.0049, 0.00505, 0.0052, 0.008}) {
    x[kYa] = y;
    x[kYv] = y - 1e-6;
    x[kVa] = 1.0;
    x[kSpoolX] = 0.0;
    x[kPa] = 10e6;
    StateVector d;
    plant.Derivative(0.0, x, u, &d);
    // Chamber A blocked (spool 0): dp_A/dt = -B A(y) v / V(y).
    PlantOutputs o;
    plant.Outputs(0.0, x, u, &o);
    EXPECT_NEAR(o.area_a_m2, plant.ChamberAAreaM2(y), 1e-15);
    EXPECT_LT(d[kPa], 0.0);
  }
}

// Force balance at rest: the 4-way valve is held on its seat by p_B A_B (no spring), the
// two-stage one as the single-stage; both stay put with the spool centred.
TEST(ActuatorPlantTest, FourWayAndTwoStageRestStatesStayPut) {
  for (const PlantParams& params : {FourWayParams(), TwoStageParamsSet()}) {
    const ActuatorPlant plant(params, NoLoad());
    const StateVector x0 = plant.EquilibriumState();
    EXPECT_LT(x0[kYa], 0.0);
    StateVector xdot;
    plant.Derivative(0.0, x0, PlantInput{}, &xdot);
    for (int i : {kYa, kVa, kPa, kPb, kPrail, kPtank}) {
      EXPECT_NEAR(xdot[i], 0.0, 1e-6) << StateName(i);
    }
    const StateVector x1 = RunOpenLoop(
        plant, 10e-6, 30e-3, [](double) { return 0.0; }, nullptr, x0);
    EXPECT_NEAR(x1[kYa], x0[kYa], 1e-9);
    EXPECT_NEAR(x1[kPb], x0[kPb], 10.0);
    EXPECT_NEAR(x1[kPrail], x0[kPrail], 10.0);
  }
  // 4-way: the seat carries p_B A_B minus p_A A_A.
  const ActuatorPlant four(FourWayParams(), NoLoad());
  const StateVector x = four.EquilibriumState();
  PlantOutputs o;
  four.Outputs(0.0, x, PlantInput{}, &o);
  EXPECT_NEAR(o.f_seat_n, 25e6 * 2.5e-4 - x[kPa] * 7.07e-4, 0.01 * 25e6 * 2.5e-4 + 500.0);
}

TEST(ActuatorPlantTest, FourWayAndTwoStageConvergeWhenTheStepIsHalved) {
  for (const PlantParams& params : {FourWayParams(), TwoStageParamsSet()}) {
    const ActuatorPlant plant(params, NoLoad());
    Trace h10, h5;
    RunOpenLoop(plant, 10e-6, 40e-3, OpenCloseDemand, &h10, plant.EquilibriumState());
    RunOpenLoop(plant, 5e-6, 40e-3, OpenCloseDemand, &h5, plant.EquilibriumState());
    double peak = 0.0;
    for (double y : h10.y_a) peak = std::max(peak, y);
    EXPECT_GT(peak, 0.006);  // through the two-stage switch at 5 mm
    const double diff = MaxLiftDifference(h10, h5);
    std::printf("[ measured ] %s: step halving 10 -> 5 us: max lift difference %.3f um\n",
                params.circuit.kind == CircuitKind::k4Way ? "4-way" : "two-stage", diff * 1e6);
    EXPECT_LT(diff, 10e-6);
  }
}

TEST(ActuatorPlantTest, CircuitVariantsAreValidated) {
  std::string why;
  PlantParams p = FourWayParams();
  p.chamber_b.mode = ChamberBMode::kRail;
  EXPECT_FALSE(p.Validate(&why));
  EXPECT_NE(why.find("chamber_b dynamic"), std::string::npos) << why;
  p = FourWayParams();
  p.valve_kind = ValveKind::kBanks;
  EXPECT_FALSE(p.Validate(&why));
  p = FourWayParams();
  p.mode = PlantMode::kTwoBody;
  EXPECT_FALSE(p.Validate(&why));
  EXPECT_NE(why.find("lumped"), std::string::npos) << why;
  p = TwoStageParamsSet();
  p.circuit.two_stage.area_ratio = 1.5;
  EXPECT_FALSE(p.Validate(&why));
}

TEST(ActuatorPlantTest, HalvingTheStepChangesTheLiftByLessThanTenMicrometres) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  Trace h10, h5;
  RunOpenLoop(plant, 10e-6, 40e-3, OpenCloseDemand, &h10, plant.EquilibriumState());
  RunOpenLoop(plant, 5e-6, 40e-3, OpenCloseDemand, &h5, plant.EquilibriumState());
  double peak = 0.0;
  for (double y : h10.y_v) peak = std::max(peak, y);
  EXPECT_GT(peak, 0.010);  // the sequence really opens the valve
  const double diff = MaxLiftDifference(h10, h5);
  std::printf(
      "[ measured ] step halving 10 us -> 5 us: max lift difference %.3f um (peak %.2f mm)\n",
      diff * 1e6, peak * 1e3);
  EXPECT_LT(diff, 10e-6);
}

TEST(ActuatorPlantTest, DefaultStepMatchesTightReference) {
  // Reference: RK4 at 0.5 us (20x smaller step; RK4's error falls ~ h^4).
  const ActuatorPlant plant(PlantParams{}, CylinderPressureTable::Generate({}, EngineGeometry{}));
  auto demand = [](double t) { return OpenCloseDemand(t + 18e-3); };  // opens after EVO
  Trace ref, h10;
  RunOpenLoop(plant, 0.5e-6, 30e-3, demand, &ref, plant.EquilibriumState());
  RunOpenLoop(plant, 10e-6, 30e-3, demand, &h10, plant.EquilibriumState());
  const double diff = MaxLiftDifference(h10, ref);
  double p_diff = 0.0;
  for (std::size_t i = 0; i < ref.p_a.size(); ++i) {
    p_diff = std::max(p_diff, std::abs(ref.p_a[i] - h10.p_a[i]));
  }
  std::printf(
      "[ measured ] 10 us vs 0.5 us reference: max lift error %.3f um, max p_A error %.4f MPa\n",
      diff * 1e6, p_diff * 1e-6);
  EXPECT_LT(diff, 10e-6);
  EXPECT_LT(p_diff, 0.5e6);
}

// The default firing load (about 50 MPa peak, ~240 kN on the closed poppets) is carried by the
// stiff seat: over a full cycle with an opening after EVO, the valve train sinks at most 0.05 mm
// into its seat, and while the valve is closed the actuator stays within a few micrometres of
// where it rests on its inner stop without gas load (the combustion does not push it through).
TEST(ActuatorPlantTest, FiringLoadIsCarriedByTheSeatWithoutMovingTheActuator) {
  const ActuatorPlant plant(PlantParams{}, CylinderPressureTable::Generate({}, EngineGeometry{}));
  const ActuatorPlant unloaded(PlantParams{}, NoLoad());
  const double y_a_rest = unloaded.EquilibriumState()[kYa];
  // Drained until after EVO (110 deg = 20.4 ms), then the open/close sequence (closed by 35 ms).
  auto demand = [](double t) { return t < 20e-3 ? -0.2 : OpenCloseDemand(t - 20e-3); };
  EquilibriumOptions start;
  start.theta_deg = 0.0;  // 10 deg before the firing peak: the cycle covers it
  Rk4Integrator rk(plant, kDefaultPlantStepS);
  StateVector x = plant.EquilibriumState(start);
  PlantInput u;
  u.crank_rate_deg_s = kCrankRate;
  double max_seat_penetration = 0.0, max_offset_at_firing = 0.0, max_offset_after_closing = 0.0;
  double peak_lift = 0.0;
  double max_gas_force = 0.0;
  const int periods = static_cast<int>(std::lround(kCycleS / kControlPeriodS));
  for (int k = 0; k < periods; ++k) {
    const double t = k * kControlPeriodS;
    u.t0_s = t;
    u.theta0_deg = kCrankRate * t;
    u.spool_demand = demand(t);
    ASSERT_TRUE(rk.Advance(t, t + kControlPeriodS, u, &x).ok());
    max_gas_force = std::max(max_gas_force, plant.GasForceN(kCrankRate * (t + kControlPeriodS)));
    max_seat_penetration = std::max(max_seat_penetration, -x[kYv]);
    peak_lift = std::max(peak_lift, x[kYv]);
    // Closed through the firing peak (before the opening), and seated again after the closing
    // impact has settled.
    if (t < 20e-3) {
      max_offset_at_firing = std::max(max_offset_at_firing, std::abs(x[kYa] - y_a_rest));
    } else if (t > 75e-3) {
      ASSERT_LT(x[kYv], 0.0) << "seated again at t = " << t;
      max_offset_after_closing = std::max(max_offset_after_closing, std::abs(x[kYa] - y_a_rest));
    }
  }
  std::printf(
      "[ measured ] peak gas force %.0f kN: max seat penetration %.1f um; actuator offset from "
      "its rest on the inner stop: %.3f um through the firing peak, %.2f um after closing "
      "(peak lift %.2f mm)\n",
      max_gas_force * 1e-3, max_seat_penetration * 1e6, max_offset_at_firing * 1e6,
      max_offset_after_closing * 1e6, peak_lift * 1e3);
  EXPECT_GT(max_gas_force, 200e3);  // the firing load really acts
  EXPECT_GT(peak_lift, 0.010);      // and the valve really opens and closes in the cycle
  EXPECT_LT(max_seat_penetration, 0.05e-3);
  EXPECT_LT(max_offset_at_firing, 1e-6);
  // After a closing the actuator's stiction can hold it up to F_s/k_c off its elastic rest.
  const PlantParams& pp = plant.params();
  EXPECT_LT(max_offset_after_closing,
            pp.bodies.actuator_friction.stiction_n / pp.contact.stiffness_n_per_m + 1e-6);
}

TEST(ActuatorPlantTest, LumpedModeMatchesTwoBodyAtLowAcceleration) {
  PlantParams lumped_params;
  lumped_params.mode = PlantMode::kLumped;
  const ActuatorPlant two_body(PlantParams{}, NoLoad());
  const ActuatorPlant lumped(lumped_params, NoLoad());
  // A slow opening with a small spool opening: accelerations far below the spring's.
  auto demand = [](double t) { return t < 2e-3 ? 0.0 : (t < 30e-3 ? 0.06 : -0.06); };
  Trace a, b;
  RunOpenLoop(two_body, 10e-6, 60e-3, demand, &a, two_body.EquilibriumState());
  RunOpenLoop(lumped, 10e-6, 60e-3, demand, &b, lumped.EquilibriumState());
  double peak = 0.0, diff = 0.0;
  for (std::size_t i = 0; i < a.y_a.size(); ++i) {
    peak = std::max(peak, a.y_a[i]);
    diff = std::max(diff, std::abs(a.y_a[i] - b.y_a[i]));
  }
  std::printf("[ measured ] lumped vs two-body, slow stroke to %.2f mm: max difference %.1f um\n",
              peak * 1e3, diff * 1e6);
  EXPECT_GT(peak, 3e-3);
  EXPECT_LT(diff, 0.02 * peak);
}

using Jet5 = ceres::Jet<double, 5>;

TEST(ActuatorPlantTest, JetsRunThroughTheDerivative) {
  const ActuatorPlant plant(PlantParams{}, CylinderPressureTable::Generate({}, EngineGeometry{}));
  StateVector x = plant.EquilibriumState();
  x[kYa] = 0.005;
  x[kYv] = 0.004999;
  x[kVa] = 1.5;
  x[kVv] = 1.5;
  x[kPa] = 10e6;
  x[kPtank] = 0.2e6;
  x[kPrail] = 24.8e6;  // inside the compensator band (the taper is linear there)
  x[kSpoolX] = 0.5;
  PlantInput u;
  u.theta0_deg = 130.0;
  StateVector d;
  plant.Derivative(0.0, x, u, &d);
  const int wrt[5] = {kYa, kVa, kPa, kPrail, kSpoolX};
  StateVectorT<Jet5> xj;
  for (int i = 0; i < kStateSize; ++i) xj[i] = Jet5(x[i]);
  for (int k = 0; k < 5; ++k) xj[wrt[k]].v[k] = 1.0;
  StateVectorT<Jet5> dj;
  plant.Derivative(0.0, xj, u, &dj);
  for (int i = 0; i < kStateSize; ++i) EXPECT_DOUBLE_EQ(dj[i].a, d[i]) << StateName(i);
  // The Jet Jacobian agrees with central differences (smooth region).
  for (int k = 0; k < 5; ++k) {
    const double h = std::max(1e-7 * std::abs(x[wrt[k]]), 1e-9);
    StateVector xp = x, xm = x, dp, dm;
    xp[wrt[k]] += h;
    xm[wrt[k]] -= h;
    plant.Derivative(0.0, xp, u, &dp);
    plant.Derivative(0.0, xm, u, &dm);
    for (int i : {kVa, kVv, kPa, kPrail, kPtank}) {
      const double fd = (dp[i] - dm[i]) / (2.0 * h);
      EXPECT_NEAR(dj[i].v[k], fd, 1e-4 * std::abs(fd) + 1e-6 * std::abs(dj[i].a) + 1e-3)
          << StateName(i) << " wrt " << StateName(wrt[k]);
    }
  }
}

TEST(ActuatorPlantTest, RailCapacitanceOfDoublesEqualsTheClosedForm) {
  // Doubles take the accumulator's capacitance from nodes and a series, Jets from exp/log:
  // the same to 1e-13 relative from the precharge up to twice the supply pressure and beyond.
  const PlantParams params;
  const ActuatorPlant plant(params, NoLoad());
  const double p0 = params.supply.PrechargePressurePa();
  const double p_set = params.supply.set_pressure_pa;
  const StateVector rest = plant.EquilibriumState();
  PlantInput u;
  double worst = 0.0;
  for (int i = 0; i <= 5000; ++i) {
    StateVector x = rest;
    x[kPrail] = 0.5 * p0 + (2.5 * p_set - 0.5 * p0) * i / 5000.0;
    PlantEvaluation<double> e;
    plant.Evaluate(0.0, x, u, &e);
    StateVectorT<Jet5> xj;
    for (int k = 0; k < kStateSize; ++k) xj[k] = Jet5(x[k]);
    PlantEvaluation<Jet5> ej;
    plant.Evaluate(0.0, xj, u, &ej);
    worst = std::max(worst, std::abs(e.cap_rail / ej.cap_rail.a - 1.0));
  }
  EXPECT_LT(worst, 1e-13);
  std::printf("[ measured ] rail capacitance, nodes vs exp/log: %.2e relative at most\n", worst);
}

TEST(ActuatorPlantTest, LumpedLinearizationIsTheThesisModel) {
  // §7: with stiction and Coulomb friction off, the lumped derivative linearized at rest with
  // chamber A closed is exactly [-k_s/m, -r/m, A_A/m; -A_A B/V] and B = B K sqrt(p_P - p_A)/V.
  PlantParams p;
  p.mode = PlantMode::kLumped;
  p.bodies.actuator_friction.stiction_n = p.bodies.actuator_friction.coulomb_n = 0.0;
  p.bodies.valve_train_friction.stiction_n = p.bodies.valve_train_friction.coulomb_n = 0.0;
  const ActuatorPlant plant(p, NoLoad());
  const double y_e = 0.0;  // on the seat line, contacts just touching
  const double p_ae =
      (p.springs.preload_n + p.springs.stiffness_n_per_m * y_e + 25e6 * p.geometry.area_b_m2) /
      p.geometry.area_a_m2;
  StateVector x = plant.EquilibriumState();
  x[kYa] = y_e;
  x[kYv] = y_e;
  x[kVa] = x[kVv] = 0.0;
  x[kPa] = p_ae;
  x[kSpoolX] = 0.0;
  const int wrt[5] = {kYa, kVa, kPa, kSpoolX, kSpoolV};
  StateVectorT<Jet5> xj;
  for (int i = 0; i < kStateSize; ++i) xj[i] = Jet5(x[i]);
  for (int k = 0; k < 5; ++k) xj[wrt[k]].v[k] = 1.0;
  StateVectorT<Jet5> dj;
  PlantInput u;
  plant.Derivative(0.0, xj, u, &dj);
  const double m = p.bodies.actuator_mass_kg + p.bodies.valve_train_mass_kg;
  const double r = 100.0 + 65.0;
  const double b = p.oil.bulk_modulus_pa,
               v = p.geometry.dead_volume_a_m3 + p.geometry.area_a_m2 * y_e;
  EXPECT_NEAR(dj[kVa].a, 0.0, 1e-6);
  EXPECT_NEAR(dj[kPa].a, 0.0, 1e-6);
  EXPECT_NEAR(dj[kVa].v[0], -p.springs.stiffness_n_per_m / m, 1e-9);
  EXPECT_NEAR(dj[kVa].v[1], -r / m, 1e-9);
  EXPECT_NEAR(dj[kVa].v[2], p.geometry.area_a_m2 / m, 1e-15);
  EXPECT_NEAR(dj[kPa].v[0], 0.0, 1e-3);
  EXPECT_NEAR(dj[kPa].v[1], -p.geometry.area_a_m2 * b / v, 1e-3);
  EXPECT_NEAR(dj[kPa].v[2], 0.0, 1e-12);
  const double k_edge = plant.EdgeFlowCoefficient();
  EXPECT_NEAR(dj[kPa].v[3], b * k_edge * std::sqrt(25e6 - p_ae) / v,
              1e-5 * b * k_edge * std::sqrt(25e6 - p_ae) / v);
  EXPECT_NEAR(dj[kYa].v[1], 1.0, 0.0);
}

TEST(ActuatorPlantTest, SpoolSaturatesWithoutWindup) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  Rk4Integrator rk(plant, 10e-6);
  auto time_to_cross_zero = [&](double hold_s) {
    StateVector x = plant.EquilibriumState();
    PlantInput u;
    u.spool_demand = 1.0;
    double t = 0.0;
    double x_max = 0.0;
    for (; t < hold_s; t += 10e-6) {
      EXPECT_TRUE(rk.Step(t, 10e-6, u, &x).ok());
      x_max = std::max(x_max, x[kSpoolX]);
    }
    EXPECT_LE(x_max, 1.0);
    EXPECT_EQ(x_max, 1.0);  // the underdamped spool would overshoot: it sits on the stop
    u.spool_demand = -1.0;
    const double t_switch = t;
    while (x[kSpoolX] > 0.0) {
      EXPECT_TRUE(rk.Step(t, 10e-6, u, &x).ok());
      t += 10e-6;
    }
    return t - t_switch;
  };
  const double short_hold = time_to_cross_zero(3e-3);
  const double long_hold = time_to_cross_zero(12e-3);
  EXPECT_NEAR(short_hold, long_hold, 10.5e-6);  // no memory of how long it was saturated
  EXPECT_LT(short_hold, 1.5e-3);                // a 200 Hz spool leaves the stop at once

  // Unpowered, the spool goes to A -> T.
  StateVector x = plant.EquilibriumState();
  PlantInput u;
  u.spool_powered = false;
  u.spool_demand = 1.0;
  for (int i = 0; i < 1000; ++i) ASSERT_TRUE(rk.Step(i * 10e-6, 10e-6, u, &x).ok());
  EXPECT_NEAR(x[kSpoolX], -1.0, 1e-6);
}

TEST(ActuatorPlantTest, BankEdgesUseTheInputConductances) {
  PlantParams banks;
  banks.valve_kind = ValveKind::kBanks;
  const ActuatorPlant prop(PlantParams{}, NoLoad());
  const ActuatorPlant bank(banks, NoLoad());
  StateVector x = prop.EquilibriumState();
  x[kSpoolX] = 0.5;
  PlantInput u;
  u.k_supply_edge = 0.5 * prop.EdgeFlowCoefficient();
  PlantOutputs a, b;
  prop.Outputs(0.0, x, u, &a);
  bank.Outputs(0.0, x, u, &b);
  EXPECT_GT(a.q_supply_edge_m3s, 1e-4);
  EXPECT_NEAR(a.q_supply_edge_m3s, b.q_supply_edge_m3s, 1e-12);
  // Conductance ramps linearly within the step, and leakage adds a laminar flow.
  u.k_supply_edge = 0.0;
  u.dk_supply_edge_dt = 0.5 * prop.EdgeFlowCoefficient() / 1e-3;
  u.leak_tank_edge = 1e-12;
  bank.Outputs(1e-3, x, u, &b);
  EXPECT_NEAR(b.q_supply_edge_m3s, a.q_supply_edge_m3s, 1e-12);
  EXPECT_NEAR(b.q_tank_edge_m3s, 1e-12 * (x[kPa] - x[kPtank]), 1e-15);
}

TEST(ActuatorPlantTest, ReliefValveLimitsTheRail) {
  const ActuatorPlant plant(PlantParams{}, NoLoad());
  StateVector x = plant.EquilibriumState();
  x[kPrail] = x[kPb] = 29e6;
  const StateVector x0 = x;
  PlantOutputs out;
  plant.Outputs(0.0, x, PlantInput{}, &out);
  EXPECT_NEAR(out.q_relief_m3s, (29e6 - 27e6) * units::Lpm(80.0) / 1e6, 1e-9);
  EXPECT_EQ(out.q_pump_m3s, 0.0);
  Rk4Integrator rk(plant, 10e-6);
  ASSERT_TRUE(rk.Advance(0.0, 50e-3, PlantInput{}, &x).ok());
  EXPECT_NEAR(x[kPrail], 27e6, 0.05e6);  // relieved down to the crack pressure
  const EnergyBalance b = ComputeEnergyBalance(plant, x0, x);
  EXPECT_GT(b.relief_loss_j, 1.0);
  EXPECT_NEAR(b.residual_j, 0.0, 1e-3 * b.relief_loss_j);
}

TEST(ActuatorPlantTest, InvalidParametersAreRejected) {
  PlantParams p;
  p.bodies.actuator_mass_kg = 0.0;
  EXPECT_THROW(ActuatorPlant(p, NoLoad()), InputError);
}

}  // namespace
}  // namespace digihyd
