#include "calibration/fit_choices.h"

#include <algorithm>
#include <thread>

#include "core/config.h"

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
  if (c.loss == "huber") {
    fo.loss = FitLoss::kHuber;
  } else if (c.loss == "cauchy") {
    fo.loss = FitLoss::kCauchy;
  } else if (c.loss == "none") {
    fo.loss = FitLoss::kNone;
  } else {
    throw InputError("fit: " + named("loss") + " must be huber, cauchy or none, got '" + c.loss +
                     "'");
  }
  fo.loss_scale = c.loss_scale;
  fo.fit_dead_volume = c.fit_dead_volume;
  fo.fit_transition_pressure = c.fit_transition_pressure;
  fo.fit_sensor_lag = !c.ideal_sensor;
  using Shape = FitOptions::OpeningShape;
  if (c.opening_shape == "select") {
    fo.opening_shape = Shape::kSelect;
  } else if (c.opening_shape == "linear") {
    fo.opening_shape = Shape::kLinear;
  } else if (c.opening_shape == "smooth") {
    fo.opening_shape = Shape::kSmooth;
  } else if (c.opening_shape == "configured") {
    fo.opening_shape = Shape::kConfigured;
  } else {
    throw InputError("fit: " + named("opening_shape") +
                     " must be select, linear, smooth or configured, got '" + c.opening_shape +
                     "'");
  }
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
