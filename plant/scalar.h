#pragma once
// Scalar helpers for code templated on double and ceres::Jet. Branches are taken on the value
// part only, so that a Jet follows the same branch as the double it extends.

#include <type_traits>

namespace digihyd::internal {

template <typename T>
double Value(const T& x) {
  if constexpr (std::is_arithmetic_v<T>) {
    return static_cast<double>(x);
  } else {
    return x.a;  // ceres::Jet
  }
}

template <typename T>
T MaxZero(const T& x) {
  return Value(x) > 0.0 ? x : T(0.0);
}

template <typename T>
T Clamp(const T& x, double lo, double hi) {
  if (Value(x) < lo) return T(lo);
  if (Value(x) > hi) return T(hi);
  return x;
}

template <typename T>
double Sign(const T& x) {
  const double v = Value(x);
  return v > 0.0 ? 1.0 : (v < 0.0 ? -1.0 : 0.0);
}

template <typename T>
T Abs(const T& x) {
  return Value(x) < 0.0 ? T(-x) : x;
}

}  // namespace digihyd::internal
