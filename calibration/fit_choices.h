#pragma once
// What a user chooses for a fit, as the front ends take it (the `digihyd fit` flags, the Python
// binding's fit() arguments), and the FitOptions it means: one translation for every front end,
// so a choice is spelled, checked and defaulted the same everywhere.

#include <string>
#include <vector>

#include "calibration/valve_fit.h"

namespace digihyd {

struct FitChoices {
  std::string loss = "huber";  // huber | cauchy | none
  double loss_scale = 3.0;     // robust threshold in robust residual scales
  bool fit_dead_volume = false;
  bool fit_transition_pressure = false;
  bool ideal_sensor = false;             // hold the p_A sensor lag at 0
  std::string opening_shape = "select";  // select | linear | smooth | configured
  bool equation_error_only = false;      // skip the output-error stage
  int threads = 0;                       // 0: every core
  std::vector<std::string> share;        // parameters shared by every log: "bulk_modulus"
};

// How a message names a choice: as the command-line flag (--opening-shape) or as the argument
// (opening_shape).
enum class ChoiceSpelling { kFlags, kArguments };

// The options of `choices`. Throws InputError ("fit: <choice> must be ..., got '...'") for a
// value it does not know and for options FitOptions::IsValid() rejects.
FitOptions FitOptionsFromChoices(const FitChoices& choices, ChoiceSpelling spelling);

}  // namespace digihyd
