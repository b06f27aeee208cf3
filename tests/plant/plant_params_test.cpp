#include "plant/plant_params.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

namespace digihyd {
namespace {

TEST(PlantParamsTest, DefaultsAreTheW20ExhaustSet) {
  const PlantParams p;
  std::string why;
  EXPECT_TRUE(p.Validate(&why)) << why;
  EXPECT_EQ(p.bodies.actuator_mass_kg + p.bodies.valve_train_mass_kg, 2.7);
  EXPECT_EQ(p.springs.stiffness_n_per_m, 1.2e5);
  EXPECT_EQ(p.geometry.area_a_m2, 7.07e-4);
  EXPECT_NEAR(p.gas.PoppetAreaM2() * p.gas.valve_count, 2.0 * 0.25 * units::kPi * 0.0555 * 0.0555,
              1e-15);
  // K = 100 L/min / sqrt(3.5 MPa) = 8.9e-7 m^3/s/sqrt(Pa).
  EXPECT_NEAR(p.proportional_valve.FlowCoefficient(), units::Lpm(100.0) / std::sqrt(3.5e6), 1e-18);
  EXPECT_EQ(p.supply.PrechargePressurePa(), 20e6);
  EXPECT_EQ(p.supply.ReliefCrackPressurePa(), 27e6);
}

TEST(PlantParamsTest, ValidateNamesTheProblem) {
  std::string why;
  PlantParams p;
  p.bodies.valve_train_mass_kg = -1.0;
  EXPECT_FALSE(p.Validate(&why));
  EXPECT_NE(why.find("valve_train_mass_kg"), std::string::npos) << why;

  p = PlantParams{};
  p.bodies.actuator_friction.coulomb_n = 600.0;  // above stiction
  EXPECT_FALSE(p.Validate(&why));
  EXPECT_NE(why.find("stiction"), std::string::npos) << why;

  p = PlantParams{};
  p.geometry.lash_m = 0.004;  // 17 mm + 4 mm > 20 mm stroke
  EXPECT_FALSE(p.Validate(&why));
  EXPECT_NE(why.find("stroke_max_m"), std::string::npos) << why;

  p = PlantParams{};
  p.supply.accumulator_precharge_ratio = 1.2;
  EXPECT_FALSE(p.Validate(&why));
  EXPECT_NE(why.find("precharge"), std::string::npos) << why;

  p = PlantParams{};
  p.chamber_b.mode = ChamberBMode::kDynamic;
  p.chamber_b.line.diameter_m = 0.0;
  EXPECT_FALSE(p.Validate(&why));
  EXPECT_NE(why.find("chamber_b line"), std::string::npos) << why;

  p = PlantParams{};
  p.oil.vapour_pressure_pa = 2e5;  // above the reservoir
  EXPECT_FALSE(p.Validate(&why));
  EXPECT_NE(why.find("vapour_pressure_pa"), std::string::npos) << why;
  EXPECT_FALSE(p.Validate(nullptr));
}

}  // namespace
}  // namespace digihyd
