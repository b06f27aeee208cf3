#include "mbdc/pressure_damping.h"

#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

PressureDampingParams Params(double k_m_s_per_mpa, double tau_s = 3e-3) {
  PressureDampingParams p;
  p.gain_m_s_per_pa = k_m_s_per_mpa * 1e-6;
  p.time_constant_s = tau_s;
  return p;
}

TEST(PressureDampingTest, AStaticPressureCostsNothing) {
  // The pressure that holds the load is not fed back: no loss of static stiffness.
  PressureDamping d(Params(0.07));
  EXPECT_TRUE(d.enabled());
  EXPECT_EQ(d.Update(0.0, 12e6), 0.0);  // the first sample initialises the filter
  for (int i = 1; i <= 100; ++i) EXPECT_NEAR(d.Update(i * 0.2e-3, 12e6), 0.0, 1e-15);
  EXPECT_DOUBLE_EQ(d.low_pass_pa(), 12e6);
  EXPECT_FALSE(PressureDamping(Params(0.0)).enabled());
}

TEST(PressureDampingTest, APressureStepIsFedBackAndFadesWithTheTimeConstant) {
  const double dt = 0.2e-3, tau = 3e-3, k = 0.07e-6;
  PressureDamping d(Params(0.07, tau));
  d.Update(0.0, 8e6);
  // Step of +5 MPa: the first corrected sample takes K (1 - dt/tau) 5 MPa off the request,
  // then it decays by (1 - dt/tau) per period.
  double c = 0.0;
  for (int i = 1; i <= 15; ++i) {
    c = d.Update(i * dt, 13e6);
    EXPECT_NEAR(c, k * 5e6 * std::pow(1.0 - dt / tau, i), 1e-12) << i;
  }
  EXPECT_GT(c, 0.0);  // a pressure above its recent level: ask for less flow
  // A drop below the level asks for more flow.
  d.Reset();
  d.Update(0.0, 8e6);
  EXPECT_LT(d.Update(dt, 6e6), 0.0);
}

// Mass on the oil column of chamber A, driven by a flow source that delivers A_A v_req:
//   m v' = A_A p~,   C_A p~' = A_A (v_req - v),   v_req = -K_d HP(p~)
// (no other damping). Without K_d the column rings at omega_h = A_A / sqrt(m C_A); with the
// K_d of zeta ~ 0.5 the ring dies out within a few periods.
double RingAmplitudeAfter(double k_m_s_per_mpa, double periods) {
  const double area = 7.07e-4, cap = 4.7e-5 / 1.2e9, mass = 8.0;
  const double omega = area / std::sqrt(mass * cap);
  const double h = 1e-6, t_end = periods * 2.0 * M_PI / omega;
  PressureDamping d(Params(k_m_s_per_mpa));
  double v = 1.0, p = 0.0, t = 0.0, peak = 0.0;  // released at 1 m/s, pressure at rest
  const double p_rest = 10e6;
  double v_req = 0.0, next_control = 0.0;
  while (t < t_end) {
    if (t >= next_control) {  // the controller samples p_A every 0.2 ms
      v_req = -d.Update(t, p_rest + p);
      next_control += 0.2e-3;
    }
    const double dv = area * p / mass, dp = area * (v_req - v) / cap;
    v += h * dv;
    p += h * dp;
    t += h;
    if (t > t_end - 2.0 * M_PI / omega) peak = std::max(peak, std::fabs(v));
  }
  return peak;
}

TEST(PressureDampingTest, DampsTheOilColumnResonance) {
  const double undamped = RingAmplitudeAfter(0.0, 6.0);
  const double damped = RingAmplitudeAfter(0.07, 6.0);
  EXPECT_GT(undamped, 0.9);  // (explicit Euler keeps the ring)
  EXPECT_LT(damped, 0.1 * undamped);
}

TEST(PressureDampingTest, RejectsBadParams) {
  EXPECT_THROW(PressureDamping(Params(-0.01)), InputError);
  EXPECT_THROW(PressureDamping(Params(NAN)), InputError);
  EXPECT_THROW(PressureDamping(Params(0.05, 0.0)), InputError);
  EXPECT_THROW(PressureDamping(Params(0.05, INFINITY)), InputError);
  EXPECT_NO_THROW(PressureDamping(Params(0.0)));
}

}  // namespace
}  // namespace digihyd
