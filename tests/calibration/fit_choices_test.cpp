// The user's fit choices (flags, Python arguments) and the FitOptions they mean: every choice
// maps to its option, defaults equal FitOptions' own, unknown values are one InputError naming
// the choice as the front end spells it.
#include "calibration/fit_choices.h"

#include <string>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

std::string MessageOf(const FitChoices& c, ChoiceSpelling spelling) {
  try {
    FitOptionsFromChoices(c, spelling);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(FitChoicesTest, DefaultsAreTheFitOptionsDefaults) {
  const FitOptions fo = FitOptionsFromChoices(FitChoices{}, ChoiceSpelling::kFlags);
  const FitOptions ref;
  EXPECT_EQ(fo.loss, ref.loss);
  EXPECT_EQ(fo.loss_scale, ref.loss_scale);
  EXPECT_EQ(fo.fit_dead_volume, ref.fit_dead_volume);
  EXPECT_EQ(fo.fit_transition_pressure, ref.fit_transition_pressure);
  EXPECT_EQ(fo.fit_sensor_lag, ref.fit_sensor_lag);
  EXPECT_EQ(fo.opening_shape, ref.opening_shape);
  EXPECT_EQ(fo.output_error, ref.output_error);
  EXPECT_EQ(fo.share_bulk_modulus, ref.share_bulk_modulus);
  EXPECT_GE(fo.num_threads, 1);  // 0: every core, at least one
}

TEST(FitChoicesTest, EveryChoiceReachesItsOption) {
  FitChoices c;
  c.loss = "cauchy";
  c.loss_scale = 2.5;
  c.fit_dead_volume = true;
  c.fit_transition_pressure = true;
  c.ideal_sensor = true;
  c.opening_shape = "smooth";
  c.equation_error_only = true;
  c.threads = 3;
  c.share = {"bulk_modulus"};
  const FitOptions fo = FitOptionsFromChoices(c, ChoiceSpelling::kArguments);
  EXPECT_EQ(fo.loss, FitLoss::kCauchy);
  EXPECT_EQ(fo.loss_scale, 2.5);
  EXPECT_TRUE(fo.fit_dead_volume);
  EXPECT_TRUE(fo.fit_transition_pressure);
  EXPECT_FALSE(fo.fit_sensor_lag);
  EXPECT_EQ(fo.opening_shape, FitOptions::OpeningShape::kSmooth);
  EXPECT_FALSE(fo.output_error);
  EXPECT_EQ(fo.num_threads, 3);
  EXPECT_TRUE(fo.share_bulk_modulus);

  using Shape = FitOptions::OpeningShape;
  for (const auto& [name, shape] :
       {std::pair{"select", Shape::kSelect}, std::pair{"linear", Shape::kLinear},
        std::pair{"configured", Shape::kConfigured}}) {
    c.opening_shape = name;
    EXPECT_EQ(FitOptionsFromChoices(c, ChoiceSpelling::kFlags).opening_shape, shape) << name;
  }
  for (const auto& [name, loss] :
       {std::pair{"huber", FitLoss::kHuber}, std::pair{"none", FitLoss::kNone}}) {
    c.loss = name;
    EXPECT_EQ(FitOptionsFromChoices(c, ChoiceSpelling::kFlags).loss, loss) << name;
  }
}

TEST(FitChoicesTest, BadChoicesNameTheFlagOrTheArgument) {
  FitChoices c;
  c.opening_shape = "cubic";
  EXPECT_EQ(MessageOf(c, ChoiceSpelling::kFlags),
            "fit: --opening-shape must be select, linear, smooth or configured, got 'cubic'");
  EXPECT_EQ(MessageOf(c, ChoiceSpelling::kArguments),
            "fit: opening_shape must be select, linear, smooth or configured, got 'cubic'");
  c = FitChoices{};
  c.loss = "l1";
  EXPECT_EQ(MessageOf(c, ChoiceSpelling::kFlags),
            "fit: --loss must be huber, cauchy or none, got 'l1'");
  c = FitChoices{};
  c.share = {"bulk_modulus", "delay_on"};
  EXPECT_NE(MessageOf(c, ChoiceSpelling::kFlags).find("--share takes bulk_modulus"),
            std::string::npos);
  c = FitChoices{};
  c.threads = -1;
  EXPECT_NE(MessageOf(c, ChoiceSpelling::kArguments).find("threads must be >= 0"),
            std::string::npos);
  c = FitChoices{};
  c.loss_scale = 0.0;  // FitOptions::IsValid's own check, with the "fit: " prefix
  EXPECT_NE(MessageOf(c, ChoiceSpelling::kFlags).find("fit: loss_scale must be > 0"),
            std::string::npos);
}

}  // namespace
}  // namespace digihyd
