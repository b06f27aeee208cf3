#include "calibration/fit_choices.h"

#include <algorithm>
#include <thread>

#include "core/config.h"
#include "core/named_choice.h"

namespace digihyd {
namespace {

std::string NameOf(const std::string& argument, ChoiceSpelling spelling) {
  if (spelling == ChoiceSpelling::kArguments) return argument;
  std::string flag = "--";
  flag += argument;
  std::replace(flag.begin(), flag.end(), '_', '-');
  return flag;
}

}  // namespace

FitOptions FitOptionsFromChoices(const FitChoices& c, ChoiceSpelling spelling) {
  auto named = [spelling](const char* argument) { return NameOf(argument, spelling); };
  FitOptions fo;
  fo.loss = NamedChoice<FitLoss>(
      "fit: " + named("loss"), c.loss,
      {{"huber", FitLoss::kHuber}, {"cauchy", FitLoss::kCauchy}, {"none", FitLoss::kNone}});
  fo.loss_scale = c.loss_scale;
  fo.fit_dead_volume = c.fit_dead_volume;
  fo.fit_transition_pressure = c.fit_transition_pressure;
  fo.fit_sensor_lag = !c.ideal_sensor;
  using Shape = FitOptions::OpeningShape;
  fo.opening_shape = NamedChoice<Shape>("fit: " + named("opening_shape"), c.opening_shape,
                                        {{"select", Shape::kSelect},
                                         {"linear", Shape::kLinear},
                                         {"smooth", Shape::kSmooth},
                                         {"configured", Shape::kConfigured}});
  fo.output_error = !c.equation_error_only;
  if (c.threads < 0) {
    throw InputError("fit: " + named("threads") + " must be >= 0 (0: every core), got " +
                     std::to_string(c.threads));
  }
  fo.num_threads = c.threads > 0
                       ? c.threads
                       : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  for (const std::string& name : c.share) {
    if (name != "bulk_modulus") {
      throw InputError("fit: " + named("share") +
                       " takes bulk_modulus (the valve parameters are always shared), got '" +
                       name + "'");
    }
    fo.share_bulk_modulus = true;
  }
  std::string why;
  if (!fo.IsValid(&why)) throw InputError("fit: " + why);
  return fo;
}

}  // namespace digihyd
