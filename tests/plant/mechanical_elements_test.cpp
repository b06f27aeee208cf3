#include "plant/mechanical_elements.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace digihyd {
namespace {

TEST(ContactTest, ElasticLawWithProgressiveDamping) {
  const ContactParams c;
  // No force without penetration, whatever the velocity.
  EXPECT_EQ(EvaluateContact(c, -1e-6, 5.0).force, 0.0);
  EXPECT_EQ(EvaluateContact(c, 0.0, 5.0).force, 0.0);
  // C0 at first contact: an impact at 5 m/s starts from zero force; near x = 0 the force grows
  // like (k + 3 r v / e_c) x, i.e. the damping ramps in over the penetration e_c.
  for (double x : {1e-15, 1e-13, 1e-11}) {
    EXPECT_NEAR(EvaluateContact(c, x, 5.0).force, (1e8 + 3.0 * 5e4 * 5.0 / 1e-5) * x,
                1e-4 * (1e8 + 3.0 * 5e4 * 5.0 / 1e-5) * x);
  }
  // Full damping beyond e_c: F = k x + r v (1 - e^-3 ~ 0.95 at x = e_c).
  const ContactForce<double> f = EvaluateContact(c, 1e-4, 0.1);
  EXPECT_NEAR(f.force, 1e8 * 1e-4 + 5e4 * (1.0 - std::exp(-30.0)) * 0.1, 1e-9);
  EXPECT_NEAR(EvaluateContact(c, 1e-5, 1.0).damping, 5e4 * (1.0 - std::exp(-3.0)), 1e-9);
  EXPECT_NEAR(f.elastic_energy, 0.5 * 1e8 * 1e-8, 1e-12);
}

TEST(ContactTest, DampingNeverPullsAndAlwaysDissipates) {
  const ContactParams c;
  // Separating fast from a shallow penetration: damping would pull; the force is clamped at 0.
  const ContactForce<double> f = EvaluateContact(c, 1e-6, -50.0);
  EXPECT_EQ(f.force, 0.0);
  EXPECT_EQ(f.damping, -1e8 * 1e-6);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xs(0.0, 1e-4), vs(-10.0, 10.0);
  for (int i = 0; i < 10000; ++i) {
    const double x = xs(rng), v = vs(rng);
    const ContactForce<double> g = EvaluateContact(c, x, v);
    EXPECT_GE(g.force, 0.0);
    EXPECT_GE(g.damping * v, 0.0);  // damping power is a loss
  }
}

// A 0.5 kg body on a fixed-step RK4 with Karnopp friction (the plant's actuator values).
struct Body {
  FrictionParams f{500.0, 75.0, 100.0, 5e-3};
  double m = 0.5, tau = 1e-4;
  double Accel(double v, double force) const {
    return (force - KarnoppFriction(f, m, tau, v, force)) / m;
  }
  void Step(double h, double force, double* y, double* v) const {
    const double k1v = Accel(*v, force), k1y = *v;
    const double k2v = Accel(*v + 0.5 * h * k1v, force), k2y = *v + 0.5 * h * k1v;
    const double k3v = Accel(*v + 0.5 * h * k2v, force), k3y = *v + 0.5 * h * k2v;
    const double k4v = Accel(*v + h * k3v, force), k4y = *v + h * k3v;
    *y += h / 6.0 * (k1y + 2 * k2y + 2 * k3y + k4y);
    *v += h / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
  }
};

TEST(KarnoppTest, ForceBelowStictionHoldsTheBodyWithoutChatter) {
  const Body body;
  double y = 0.0, v = 0.0;
  int sign_changes = 0;
  double last_v = 0.0;
  for (int i = 0; i < 100000; ++i) {  // 1 s at 10 us
    body.Step(10e-6, 450.0, &y, &v);
    if (v * last_v < 0.0) ++sign_changes;
    last_v = v;
  }
  EXPECT_EQ(y, 0.0);
  EXPECT_EQ(v, 0.0);
  EXPECT_EQ(sign_changes, 0);
}

TEST(KarnoppTest, ResidualVelocityInTheBandDecaysMonotonically) {
  const Body body;
  double y = 0.0, v = 4e-3;  // inside the band, force below stiction
  double last = v;
  for (int i = 0; i < 5000; ++i) {
    body.Step(10e-6, -300.0, &y, &v);
    EXPECT_GE(v, 0.0);
    EXPECT_LE(v, last);
    last = v;
  }
  EXPECT_LT(v, 1e-12);
  EXPECT_NEAR(y, 4e-3 * 1e-4, 1e-8);  // drift = v0 * tau
}

TEST(KarnoppTest, SlidingBodyStopsAndStaysStopped) {
  // Coasting at 0.3 m/s under a force below stiction: Coulomb + viscous friction stop it; it must
  // then stay stopped (no reversal, no chatter around v = 0).
  const Body body;
  double y = 0.0, v = 0.3;
  int sign_changes = 0;
  double last_v = v;
  for (int i = 0; i < 50000; ++i) {
    body.Step(10e-6, 20.0, &y, &v);
    if (v * last_v < 0.0) ++sign_changes;
    if (v != 0.0) last_v = v;
  }
  EXPECT_LE(sign_changes, 0);
  EXPECT_LT(std::abs(v), 1e-12);
  const double y_stop = y;
  for (int i = 0; i < 10000; ++i) body.Step(10e-6, 20.0, &y, &v);
  EXPECT_NEAR(y, y_stop, 1e-12);
}

TEST(KarnoppTest, ForceAboveStictionBreaksAway) {
  const Body body;
  double y = 0.0, v = 0.0;
  for (int i = 0; i < 1000; ++i) body.Step(10e-6, 600.0, &y, &v);
  EXPECT_GT(v, 0.1);
  // In slip the friction is Coulomb + viscous.
  EXPECT_NEAR(KarnoppFriction(body.f, body.m, body.tau, 0.5, 600.0), 75.0 + 50.0, 1e-12);
  EXPECT_NEAR(KarnoppFriction(body.f, body.m, body.tau, -0.5, 600.0), -75.0 - 50.0, 1e-12);
  // Breakaway inside the band: stiction opposes the applied force.
  EXPECT_NEAR(KarnoppFriction(body.f, body.m, body.tau, 0.0, -600.0), -500.0, 1e-12);
}

TEST(KarnoppTest, WithoutStictionAndCoulombTheLawIsViscous) {
  FrictionParams f{0.0, 0.0, 165.0, 5e-3};
  for (double v : {-1.0, -1e-3, 0.0, 1e-4, 2.0}) {
    EXPECT_DOUBLE_EQ(KarnoppFriction(f, 2.7, 1e-4, v, 123.0), 165.0 * v);
    EXPECT_DOUBLE_EQ(KarnoppFriction(f, 2.7, 1e-4, v, 0.0), 165.0 * v);
  }
}

}  // namespace
}  // namespace digihyd
