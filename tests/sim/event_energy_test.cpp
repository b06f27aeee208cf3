#include "sim/event_energy.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/cylinder_pressure.h"
#include "core/units.h"

namespace digihyd {
namespace {

ActuatorPlant MakePlant() {
  return ActuatorPlant(PlantParams{}, CylinderPressureTable::NoLoad(0.3e6));
}

TEST(EventEnergyTest, SplitAngleIsTheMiddleOfThePlateau) {
  EXPECT_DOUBLE_EQ(EventSplitAngleDeg(200.0, 260.0), 230.0);
  // A plateau across the 720 deg boundary.
  EXPECT_DOUBLE_EQ(EventSplitAngleDeg(700.0, 20.0), 0.0);
}

TEST(EventEnergyTest, AccumulatorTermsSharesAndEfficiencyOfOneEvent) {
  const ActuatorPlant plant = MakePlant();
  const StateVector a = plant.EquilibriumState();
  StateVector b = a;
  b[kEPump] += 100.0;
  b[kEInA] += 60.0;
  b[kEInB] += 4.0;
  b[kELossSupplyEdge] += 25.0;
  b[kELossTankEdge] += 5.0;
  b[kELossRelief] += 2.0;
  b[kELossActuatorLine] += 1.0;
  b[kELossPumpLine] += 0.5;
  b[kELossTankLine] += 0.25;
  b[kELossPipes] += 1.75;
  const EventEnergy open = EventEnergyBetween(plant, 0.0, a, 0.01, b, true, 100.0);
  EXPECT_DOUBLE_EQ(open.balance.pump_j, 100.0);
  EXPECT_DOUBLE_EQ(open.hydraulic_j, 60.0);  // Eq. 14: chamber A
  EXPECT_DOUBLE_EQ(open.efficiency, 0.6);
  EXPECT_DOUBLE_EQ(open.share_supply_edge, 0.25);
  EXPECT_DOUBLE_EQ(open.share_tank_edge, 0.05);
  EXPECT_DOUBLE_EQ(open.share_relief, 0.02);
  EXPECT_DOUBLE_EQ(open.line_loss_actuator_j, 1.0);
  EXPECT_DOUBLE_EQ(open.line_loss_pump_j, 0.5);
  EXPECT_DOUBLE_EQ(open.line_loss_tank_j, 0.25);
  EXPECT_DOUBLE_EQ(open.line_loss_b_j, 0.0);
  const EventEnergy close = EventEnergyBetween(plant, 0.01, a, 0.02, b, false, 200.0);
  EXPECT_DOUBLE_EQ(close.hydraulic_j, 4.0);          // Eq. 15: chamber B
  EXPECT_DOUBLE_EQ(close.share_supply_edge, 0.125);  // of the cycle's 200 J
  // No pump energy: no efficiency or shares.
  const EventEnergy none = EventEnergyBetween(plant, 0.0, a, 0.01, a, true, 0.0);
  EXPECT_TRUE(std::isnan(none.efficiency));
  EXPECT_TRUE(std::isnan(none.share_supply_edge));
}

// A known force/velocity profile: constant pressures, v_a = V sin(pi t / T) over [0, T], the
// valve train at y_v = 0 (spring force = preload). Accelerating on [0, T/2], decelerating on
// [T/2, T]; integral of v over each half = V T / pi.
TEST(EventEnergyTest, MechanicalTermsOfAKnownForceVelocityProfile) {
  const ActuatorPlant plant = MakePlant();
  const PlantParams& p = plant.params();
  EventEnergyMeter meter(plant);
  StateVector x = plant.EquilibriumState();
  x[kPa] = 10e6;
  x[kPrail] = 25e6;
  x[kYv] = 0.0;
  x[kVa] = 0.0;
  const double f_act = 10e6 * p.geometry.area_a_m2 - 25e6 * p.geometry.area_b_m2;
  EXPECT_DOUBLE_EQ(meter.ActuatorForceN(x), f_act);
  EXPECT_DOUBLE_EQ(meter.SpringForceN(x), p.springs.preload_n);
  const double v_max = 3.0, period = 0.004;
  const int n = 4000;
  meter.Start(0.0, 0.5 * period, x);
  for (int i = 1; i <= n; ++i) {
    const double t = period * i / n;
    x[kVa] = v_max * std::sin(units::kPi * t / period);
    meter.Add(t, x);
  }
  CycleEventEnergy out;
  meter.Finish(period, x, &out);
  const double integral_v = v_max * period / units::kPi;
  EXPECT_NEAR(out.opening.mechanical_accel_j, f_act * integral_v, 1e-5 * f_act * integral_v);
  EXPECT_DOUBLE_EQ(out.opening.recoverable_decel_j, 0.0);
  EXPECT_DOUBLE_EQ(out.closing.mechanical_accel_j, 0.0);
  const double rec = -(f_act - p.springs.preload_n) * integral_v;
  EXPECT_NEAR(out.closing.recoverable_decel_j, rec, 1e-5 * std::abs(rec));
  EXPECT_NEAR(out.split_time_s, 0.5 * period, 1e-12);
}

}  // namespace
}  // namespace digihyd
