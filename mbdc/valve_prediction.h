#pragma once
// What a model-based controller predicts of its own valves (controllers.md §6, "Timing"): the
// mean opening of one on/off valve over a time window, from the controller's copy of the
// valve state (valvebank/on_off_valve.h), faults included:
//
//   x_mean(a, b) = 1/(b - a) * integral_a^b x(t) dt
//
// Linear ramps: exact, in closed form over the (at most two) motion segments in force in the
// window. Smooth ramps: composite Simpson (8 subintervals) between the valve's kinks
// (error ~1e-4 of a stroke at most).
// No allocation; bounded time.

#include "valvebank/on_off_valve.h"

namespace digihyd {

// b > a required.
double MeanOpening(const OnOffValve& valve, const OnOffValveState& state, double a, double b);

// K_eff * x_mean: the mean conductance over [a, b] [m^3/s/sqrt(Pa)].
inline double MeanConductance(const OnOffValve& valve, const OnOffValveState& state, double a,
                              double b) {
  return valve.FlowCoefficient(state) * MeanOpening(valve, state, a, b);
}

}  // namespace digihyd
