#pragma once
// One classical Runge-Kutta (RK4) step, shared by the plant's reference integrator
// (plant/integrator.h) and the fit's chamber-A re-simulation (calibration/fit_residual_model.h):
//
//   k1 = f(t, x0), k2 = f(t + h/2, x0 + h/2 k1), k3 = f(t + h/2, x0 + h/2 k2),
//   k4 = f(t + h, x0 + h k3),  x1 = x0 + h/6 (k1 + 2 k2 + 2 k3 + k4)
//
// X is any type with x + double*x (a StateVector, a double, a ceres::Jet); rate(t, x) returns
// dx/dt as an X. The stage times are passed in order t, t + h/2, t + h/2, t + h.

namespace digihyd {

template <typename X, typename Rate>
X Rk4Step(double t, double h, const X& x0, Rate&& rate) {
  const X k1 = rate(t, x0);
  const X k2 = rate(t + 0.5 * h, X(x0 + (0.5 * h) * k1));
  const X k3 = rate(t + 0.5 * h, X(x0 + (0.5 * h) * k2));
  const X k4 = rate(t + h, X(x0 + h * k3));
  return x0 + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

}  // namespace digihyd
