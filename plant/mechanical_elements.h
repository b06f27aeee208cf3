#pragma once
// Contact law and stick-slip friction of the plant bodies (ehva-model.md §2), templated on the
// scalar (double or ceres::Jet).

#include <cmath>

#include "plant/plant_params.h"
#include "plant/scalar.h"

namespace digihyd {

// Elastic contact with progressive damping:
//   F_c = k_c*x + r_c*(1 - exp(-3*x/e_c))*v    for x > 0, else 0,
// with x the penetration and v = dx/dt. The damping factor starts at 0, so the force is C0 at
// first contact, and the total is clamped at 0 so damping only pushes the bodies apart.
template <typename T>
struct ContactForce {
  T force;           // >= 0, pushes the bodies apart
  T damping;         // force - k_c*x: the dissipative part (damping * v >= 0 always)
  T elastic_energy;  // k_c*x^2/2
};

template <typename T>
ContactForce<T> EvaluateContact(const ContactParams& c, const T& x, const T& v) {
  using std::exp;
  ContactForce<T> out{T(0.0), T(0.0), T(0.0)};
  if (internal::Value(x) <= 0.0) return out;
  const T elastic = c.stiffness_n_per_m * x;
  T damping = c.damping_n_s_per_m * (1.0 - exp(-3.0 * x / c.full_damping_penetration_m)) * v;
  if (internal::Value(elastic + damping) < 0.0) damping = -elastic;  // never pulls
  out.force = elastic + damping;
  out.damping = damping;
  out.elastic_energy = 0.5 * c.stiffness_n_per_m * x * x;
  return out;
}

// Karnopp stick-slip friction on a body with velocity v and all other forces f_applied
// (positive along v). Returns the friction force opposing motion (subtract it from f_applied).
//   |v| >= band:              sign(v) [F_c + (F_s - F_c) exp(-((|v| - band)/v_st)^2)] + b*v
//   |v| <  band, |f| <  F_s:  f_applied + m*v/tau                     (stick: a = -v/tau)
//   |v| <  band, |f| >= F_s:  F_s*sign(f_applied) + b*v               (breakaway)
// The stick branch holds the body exactly (the friction cancels the applied force) and pulls
// the small residual velocity to zero with a rate 1/tau the fixed step resolves, so a stuck
// body neither drifts nor chatters. Breakaway and slip meet continuously at the band edge.
// With F_s = F_c = 0 the law is purely viscous (b*v), which the linearization of the lumped
// mode relies on.
// Above this exponent exp(-x) underflows to exactly 0.0 (IEEE double: e^-745.2 < 2^-1075).
inline constexpr double kStribeckUnderflow = 746.0;

template <typename T>
T KarnoppFriction(const FrictionParams& f, double mass_kg, double restoring_time_s, const T& v,
                  const T& f_applied) {
  using std::exp;
  const double vv = internal::Value(v);
  if (vv >= f.stick_velocity_m_s || vv <= -f.stick_velocity_m_s) {
    const double sign = internal::Sign(v);
    T excess = (sign * v - f.stick_velocity_m_s) / f.stribeck_velocity_m_s;
    const T e2 = excess * excess;
    // exp(-e2) is exactly 0 in double from e2 > 745.2 on (|v| above the band by 27 v_st):
    // the same level without the library call, in most of every stroke.
    if (internal::Value(e2) > kStribeckUnderflow)
      return sign * T(f.coulomb_n) + f.viscous_n_s_per_m * v;
    const T level = f.coulomb_n + (f.stiction_n - f.coulomb_n) * exp(-e2);
    return sign * level + f.viscous_n_s_per_m * v;
  }
  const double fa = internal::Value(f_applied);
  if (fa < f.stiction_n && fa > -f.stiction_n) {
    return f_applied + (mass_kg / restoring_time_s) * v;
  }
  return f.stiction_n * internal::Sign(f_applied) + f.viscous_n_s_per_m * v;
}

}  // namespace digihyd
