#include "plant/rosenbrock_integrator.h"

#include <algorithm>
#include <cmath>
#include <string>

#include <ceres/jet.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "core/config.h"
#include "core/units.h"

namespace digihyd {

namespace {

constexpr int kN = RosenbrockIntegrator::kImplicitSize;
constexpr int kD = RosenbrockIntegrator::kDynamicSize;
constexpr int kA = RosenbrockIntegrator::kAccumulatorSize;
// The factorization of I - gamma h_f J is reused while h / h_f stays in [0.8, 1.25] (wider
// bands were tried: [0.5, 2] saved 37 % of the factorizations but cost 29 % more rejections).
constexpr double kRefactorAbove = 1.25;
constexpr double kRefactorBelow = 0.8;
constexpr double kStretch = 1.05;
// Implicit indices: the positions y_a, y_v and the reduced (velocity, pressure) rows.
constexpr int kPositionRows[2] = {0, 2};
constexpr int kReducedRows[5] = {1, 3, 4, 5, 6};
constexpr int kPressureRows[] = {kPa, kPb, kPrail, kPtank};

}  // namespace

bool RosenbrockOptions::IsValid(std::string* why) const {
  auto fail = [why](const char* m) {
    if (why != nullptr) *why = m;
    return false;
  };
  if (!(min_step_s > 0.0) || !(max_step_s >= min_step_s) || !std::isfinite(max_step_s)) {
    return fail("fast integrator: steps must satisfy 0 < min_step <= max_step");
  }
  if (!(initial_step_s >= min_step_s) || !(initial_step_s <= max_step_s)) {
    return fail("fast integrator: initial step must lie in [min_step, max_step]");
  }
  if (!(relative_tolerance > 0.0) || relative_tolerance > 0.1) {
    return fail("fast integrator: relative tolerance must be in (0, 0.1]");
  }
  if (!(position_tolerance_m > 0.0) || !(velocity_tolerance_m_s > 0.0) ||
      !(pressure_tolerance_pa > 0.0) || !(spool_tolerance > 0.0)) {
    return fail("fast integrator: absolute tolerances must be > 0");
  }
  if (jacobian_max_age_steps < 1) return fail("fast integrator: Jacobian age must be >= 1");
  if (!(event_penetration_m > 0.0) || !(event_velocity_m_s > 0.0) || !(event_spool > 0.0) ||
      !(min_event_step_s > 0.0)) {
    return fail("fast integrator: switch location tolerances must be > 0");
  }
  return true;
}

void RosenbrockIntegrator::SetQuadratureWeights(Tableau* t) {
  // For a state with a zero row in J the transformed stages are u_j = gamma (h f_j +
  // sum_l C_jl u_l): with f = unit rate at stage i and h = 1, b_i = sum_j m_j u_j.
  for (int i = 0; i < t->stages; ++i) {
    double u[kMaxStages] = {};
    double bi = 0.0;
    for (int j = 0; j < t->stages; ++j) {
      double s = j == i ? 1.0 : 0.0;
      for (int l = 0; l < j; ++l) s += t->c_coupling[j][l] * u[l];
      u[j] = t->gamma * s;
      bi += t->m[j] * u[j];
    }
    t->b[i] = bi;
  }
}

RosenbrockIntegrator::Tableau RosenbrockIntegrator::MakeTableau(RosenbrockMethod method) {
  Tableau t;
  if (method == RosenbrockMethod::kRos2) {
    // Verwer et al. (1999): W k1 = f(y), W k2 = f(y + h k1) - 2 k1, y+ = y + h (3 k1 + k2) / 2,
    // embedded y + h k1; transformed with u_i = gamma h k_i.
    const double g = 1.0 + 1.0 / std::sqrt(2.0);
    t.stages = 2;
    t.embedded_order = 1;
    t.gamma = g;
    t.a[1][0] = 1.0 / g;
    t.c_coupling[1][0] = -2.0 / g;
    t.c[1] = 1.0;
    t.m[0] = 1.5 / g;
    t.m[1] = 0.5 / g;
    t.e[0] = 0.5 / g;
    t.e[1] = 0.5 / g;
    SetQuadratureWeights(&t);
    return t;
  }
  // ROS34PW2 (Rang & Angermann 2005), transformed from its (alpha, gamma, b, b^) form:
  // a = alpha Gamma^-1, C = diag(1/gamma) - Gamma^-1, m = b Gamma^-1, e = (b - b^) Gamma^-1.
  t.stages = 4;
  t.embedded_order = 2;
  t.gamma = 0.435866521508459;
  t.a[1][0] = 2.0;
  t.a[2][0] = 1.4192173174557647;
  t.a[2][1] = -0.2592322116729697;
  t.a[3][0] = 4.18476048231916;
  t.a[3][1] = -0.28519201735549593;
  t.a[3][2] = 2.294280360279042;
  t.c_coupling[1][0] = -4.588560720558084;
  t.c_coupling[2][0] = -4.18476048231916;
  t.c_coupling[2][1] = 0.28519201735549593;
  t.c_coupling[3][0] = -6.368179200128358;
  t.c_coupling[3][1] = -6.795620944466837;
  t.c_coupling[3][2] = 2.870098604331056;
  t.c[1] = 0.871733043016918;
  t.c[2] = 0.7315799577888524;
  t.c[3] = 1.0;
  t.m[0] = 4.1847604823191595;
  t.m[1] = -0.2851920173554956;
  t.m[2] = 2.2942803602790414;
  t.m[3] = 1.0;
  t.e[0] = 0.2777499476479679;
  t.e[1] = -1.4032398951759992;
  t.e[2] = 1.7726301276675507;
  t.e[3] = 0.5;
  SetQuadratureWeights(&t);
  return t;
}

RosenbrockIntegrator::RosenbrockIntegrator(const ActuatorPlant& plant,
                                           const RosenbrockOptions& options)
    : plant_(plant),
      options_(options),
      tableau_(MakeTableau(options.method)),
      quiet_tableau_(MakeTableau(RosenbrockMethod::kRos2)),
      max_pressure_pa_(2.0 * plant.HighestSupplyPressurePa()) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError(why);
  scale_abs_[kYa] = scale_abs_[kYv] = options.position_tolerance_m;
  scale_abs_[kVa] = scale_abs_[kVv] = options.velocity_tolerance_m_s;
  scale_abs_[kPa] = scale_abs_[kPb] = scale_abs_[kPrail] = scale_abs_[kPtank] =
      options.pressure_tolerance_pa;
  scale_abs_[kSpoolX] = options.spool_tolerance;
  // The spool velocity is not controlled (its error shows in the position one step later).
  scale_abs_[kSpoolV] = 1e300;
  for (int i = 0; i < 4; ++i) switch_tolerance_[i] = options.event_penetration_m;
  switch_tolerance_[4] = switch_tolerance_[5] = options.event_velocity_m_s;
  switch_tolerance_[6] = switch_tolerance_[7] = options.event_spool;
  switch_tolerance_[8] = options.event_pressure_pa;
  for (auto& u : stage_u_) u.setZero();
  Reset();
}

void RosenbrockIntegrator::Reset() {
  h_next_ = options_.initial_step_s;
  last_error_limited_h_ = 0.0;
  last_error_limited_norm_ = 1.0;
  jacobian_valid_ = false;
  jacobian_age_ = 0;
  w_.h = w_quiet_.h = -1.0;
  stats_ = {};
}

std::uint32_t RosenbrockIntegrator::ActiveSet(double t, const StateVector& x, const PlantInput& u,
                                              const PlantEvaluation<double>& e) const {
  const PlantParams& p = plant_.params();
  const bool lumped = p.mode == PlantMode::kLumped;
  const double lash = p.geometry.lash_m;
  const double y_v = lumped ? x[kYa] - lash : x[kYv];
  const double v_v = lumped ? x[kVa] : x[kVv];
  std::uint32_t s = 0;
  int bit = 0;
  auto set = [&s, &bit](bool b) {
    if (b) s |= 1u << bit;
    ++bit;
  };
  // Contacts (penetration > 0), the same arguments as ActuatorPlant::Evaluate.
  set(-y_v > 0.0);
  set(-lash - x[kYa] > 0.0);
  set(x[kYa] - p.geometry.stroke_max_m > 0.0);
  set(!lumped && x[kYa] - x[kYv] - lash > 0.0);
  // Friction: inside the stick band (stick or breakaway) or slipping, and the direction.
  const double band_a = p.bodies.actuator_friction.stick_velocity_m_s;
  const double band_v = p.bodies.valve_train_friction.stick_velocity_m_s;
  // (The direction only while slipping: a stuck body's residual velocity flips sign freely.)
  const bool stuck_a = std::abs(x[kVa]) < band_a;
  const bool stuck_v = std::abs(v_v) < band_v;
  const double fs_a =
      (lumped ? p.bodies.actuator_friction.stiction_n + p.bodies.valve_train_friction.stiction_n
              : p.bodies.actuator_friction.stiction_n);
  const double fs_v = p.bodies.valve_train_friction.stiction_n;
  set(stuck_a);
  set(!stuck_a && x[kVa] > 0.0);
  // Stick or breakaway inside the band, while the valve is off its seat (on the seat the
  // applied force swings with micrometres of contact deflection; see SwitchFraction).
  const bool free = ValveOffSeat(x);
  set(free && stuck_a && std::abs(e.f_applied_a_n) >= fs_a);
  set(stuck_v);
  set(!stuck_v && v_v > 0.0);
  set(free && stuck_v && std::abs(e.f_applied_v_n) >= fs_v);
  // Edges open.
  if (p.valve_kind == ValveKind::kProportional) {
    const double xe = std::clamp(x[kSpoolX], -1.0, 1.0) + p.proportional_valve.zero_offset;
    set(xe > 0.0);
    set(xe < 0.0);
    set(std::abs(x[kSpoolX]) >= 1.0);
  } else {
    const double dt = t - u.t0_s;
    set(u.k_supply_edge + u.dk_supply_edge_dt * dt > 0.0);
    set(u.k_tank_edge + u.dk_tank_edge_dt * dt > 0.0);
  }
  // Two-stage piston: the area blend (a kink of dA/dy at each end).
  const TwoStageParams& ts = p.circuit.two_stage;
  if (ts.enabled) {
    const double lift = x[kYa] - lash - ts.switch_lift_m;
    set(lift > 0.0);
    set(lift > ts.blend_m);
  }
  // Nodes at the vapour floor.
  const double floor = plant_.FloorPressurePa();
  set(x[kPb] <= floor && p.chamber_b.mode == ChamberBMode::kDynamic);
  set(x[kPa] <= floor);
  set(x[kPrail] <= floor);
  set(x[kPtank] <= floor);
  return s;
}

void RosenbrockIntegrator::EvaluateJacobian(double t, const StateVector& x, const PlantInput& u,
                                            std::uint32_t active_set) {
  // The Jet vectors are members, built once: the derivative reads and writes only the dynamic
  // states (y_a .. spool_v), so only those are set here (the accumulators stay zero).
  JetStateVector& xj = jet_x_;
  JetStateVector& dj = jet_dx_;
  for (int i = 0; i < kD; ++i) xj[i] = JacobianJet(x[i]);
  for (int k = 0; k < kN; ++k) xj[kImplicitStates[k]].v[k] = 1.0;
  plant_.DynamicsDerivative(t, xj, u, &dj);  // (J reads the implicit rows only)
  for (int r = 0; r < kN; ++r) {
    for (int k = 0; k < kN; ++k) jacobian_[r][k] = dj[kImplicitStates[r]].v[k];
  }
  // y' = v: each position row is a unit row at a velocity column (v_a, or v_v; the lumped model
  // has y_v' = v_a).
  reduced_ = true;
  for (int k = 0; k < 2; ++k) {
    const int pr = kPositionRows[k];
    int unit = -1;
    for (int c = 0; c < kN; ++c) {
      const double v = jacobian_[pr][c];
      if (v == 1.0 && unit < 0 && (c == 1 || c == 3)) {
        unit = c;
      } else if (v != 0.0) {
        reduced_ = false;
      }
    }
    if (unit < 0) reduced_ = false;
    position_velocity_[k] = unit;
    reduced_velocity_[k] = unit == 1 ? 0 : 1;  // its column in the complement (kReducedRows)
  }
  jacobian_valid_ = true;
  jacobian_age_ = 0;
  jacobian_active_set_ = active_set;
  w_.h = w_quiet_.h = -1.0;
  ++stats_.jacobians;
}

namespace {

// inv <- a^-1 for an n x n matrix (row stride kStride), LU with partial pivoting then column by
// column. a is overwritten.
// Partial pivoting at column k of the n x n matrix a (row stride kStride): the row below k with
// the largest |a[r][k]| swapped into row k; returns that row.
template <int kStride>
int SwapInPivotRow(int n, int k, double (*a)[kStride]) {
  int p = k;
  double best = std::abs(a[k][k]);
  for (int r = k + 1; r < n; ++r) {
    if (std::abs(a[r][k]) > best) {
      best = std::abs(a[r][k]);
      p = r;
    }
  }
  if (p != k) {
    for (int c = 0; c < n; ++c) std::swap(a[k][c], a[p][c]);
  }
  return p;
}

template <int kStride>
void InvertInPlace(int n, double (*a)[kStride], double (*inv)[kStride]) {
  int pivot[kStride];
  for (int k = 0; k < n; ++k) {
    pivot[k] = SwapInPivotRow<kStride>(n, k, a);
    const double d = 1.0 / a[k][k];
    for (int r = k + 1; r < n; ++r) {
      const double f = a[r][k] * d;
      a[r][k] = f;
      for (int c = k + 1; c < n; ++c) a[r][c] -= f * a[k][c];
    }
  }
  for (int col = 0; col < n; ++col) {
    double b[kStride];
    for (int k = 0; k < n; ++k) b[k] = k == col ? 1.0 : 0.0;
    for (int k = 0; k < n; ++k) std::swap(b[k], b[pivot[k]]);
    for (int r = 1; r < n; ++r) {
      for (int c = 0; c < r; ++c) b[r] -= a[r][c] * b[c];
    }
    for (int r = n - 1; r >= 0; --r) {
      for (int c = r + 1; c < n; ++c) b[r] -= a[r][c] * b[c];
      b[r] /= a[r][r];
    }
    for (int r = 0; r < n; ++r) inv[r][col] = b[r];
  }
}

// The inverse of the n x n matrix a (overwritten) by Gauss-Jordan elimination with partial
// pivoting (Numerical Recipes' gaussj, rows only), written transposed into inv_t[column][row]
// (rows padded to kPad). For the 5x5 complement: no separate triangular sweeps per column.
template <int n, int kPad>
void InvertGaussJordan(double (&a)[n][n], double (&inv_t)[n][kPad]) {
  int pivot[n];
  for (int k = 0; k < n; ++k) {
    pivot[k] = SwapInPivotRow<n>(n, k, a);
    const double d = 1.0 / a[k][k];
    a[k][k] = 1.0;
    for (int c = 0; c < n; ++c) a[k][c] *= d;
    for (int r = 0; r < n; ++r) {
      if (r == k) continue;
      const double f = a[r][k];
      a[r][k] = 0.0;
      for (int c = 0; c < n; ++c) a[r][c] -= f * a[k][c];
    }
  }
  // Row swaps of the matrix are column swaps of its inverse, undone in reverse order.
  for (int k = n - 1; k >= 0; --k) {
    if (pivot[k] != k) {
      for (int r = 0; r < n; ++r) std::swap(a[r][k], a[r][pivot[k]]);
    }
  }
  for (int c = 0; c < n; ++c) {
    for (int r = 0; r < n; ++r) inv_t[c][r] = a[r][c];
    for (int r = n; r < kPad; ++r) inv_t[c][r] = 0.0;
  }
}

}  // namespace

void RosenbrockIntegrator::Factorize(const Tableau& tb, double h, WMatrix* wm) {
  // Reuse the factorization of I - gamma h_f J while h stays within 20 % of h_f: the step then
  // uses the W-matrix of (h_f/h) J, which a W-method allows.
  if (wm->h > 0.0 && h <= kRefactorAbove * wm->h && h >= kRefactorBelow * wm->h) return;
  const double gh = tb.gamma * h;
  if (reduced_) {
    // W u = b with u_p = b_p + gh u_v(p) on the position rows p: the other rows give
    // (W_qq + gh W_qp at the columns v(p)) u_q = b_q - W_qp b_p, with W = I - gh J.
    double m[kReducedSize][kReducedSize];
    for (int i = 0; i < kReducedSize; ++i) {
      const int q = kReducedRows[i];
      for (int j = 0; j < kReducedSize; ++j) {
        m[i][j] = (i == j ? 1.0 : 0.0) - gh * jacobian_[q][kReducedRows[j]];
      }
      for (int k = 0; k < 2; ++k) {
        const double w_qp = -gh * jacobian_[q][kPositionRows[k]];
        wm->coupling[i][k] = w_qp;
        m[i][reduced_velocity_[k]] += gh * w_qp;
      }
    }
    InvertGaussJordan(m, wm->reduced_inverse_t);
  } else {
    double w[kN][kN];
    for (int r = 0; r < kN; ++r) {
      for (int k = 0; k < kN; ++k) w[r][k] = (r == k ? 1.0 : 0.0) - gh * jacobian_[r][k];
    }
    InvertInPlace<kN>(kN, w, wm->inverse);
  }
  wm->h = h;
  wm->gh = gh;
  ++stats_.factorizations;
}

void RosenbrockIntegrator::Solve(const WMatrix& w, double* b) const {
  // b <- W^-1 b with the explicit inverse: a dense product vectorizes and has no dependency
  // chain, unlike the two triangular sweeps.
  if (reduced_) {
    double rhs[kReducedSize], out[kReducedSize];
    const double b0 = b[kPositionRows[0]], b1 = b[kPositionRows[1]];
    for (int i = 0; i < kReducedSize; ++i) {
      rhs[i] = b[kReducedRows[i]] - w.coupling[i][0] * b0 - w.coupling[i][1] * b1;
    }
    // Column by column over the padded columns of the inverse (three SSE2 pairs each).
#if defined(__SSE2__)
    __m128d a0 = _mm_setzero_pd(), a1 = _mm_setzero_pd(), a2 = _mm_setzero_pd();
    for (int c = 0; c < kReducedSize; ++c) {
      const __m128d r = _mm_set1_pd(rhs[c]);
      const double* col = w.reduced_inverse_t[c];
      a0 = _mm_add_pd(a0, _mm_mul_pd(_mm_loadu_pd(col), r));
      a1 = _mm_add_pd(a1, _mm_mul_pd(_mm_loadu_pd(col + 2), r));
      a2 = _mm_add_pd(a2, _mm_mul_pd(_mm_loadu_pd(col + 4), r));
    }
    double acc[kReducedPad];
    _mm_storeu_pd(acc, a0);
    _mm_storeu_pd(acc + 2, a1);
    _mm_storeu_pd(acc + 4, a2);
#else
    double acc[kReducedPad] = {};
    for (int c = 0; c < kReducedSize; ++c) {
      for (int r = 0; r < kReducedPad; ++r) acc[r] += w.reduced_inverse_t[c][r] * rhs[c];
    }
#endif
    for (int r = 0; r < kReducedSize; ++r) out[r] = acc[r];
    for (int i = 0; i < kReducedSize; ++i) b[kReducedRows[i]] = out[i];
    b[kPositionRows[0]] = b0 + w.gh * b[position_velocity_[0]];
    b[kPositionRows[1]] = b1 + w.gh * b[position_velocity_[1]];
    return;
  }
  double out[kN];
  for (int r = 0; r < kN; ++r) {
    double s = 0.0;
    for (int c = 0; c < kN; ++c) s += w.inverse[r][c] * b[c];
    out[r] = s;
  }
  for (int r = 0; r < kN; ++r) b[r] = out[r];
}

void RosenbrockIntegrator::SwitchingFunctions(const StateVector& x, double* g) const {
  const PlantParams& p = plant_.params();
  const bool lumped = p.mode == PlantMode::kLumped;
  const double lash = p.geometry.lash_m;
  const double y_v = lumped ? x[kYa] - lash : x[kYv];
  const double v_v = lumped ? x[kVa] : x[kVv];
  // Contact penetrations, as in ActuatorPlant::Evaluate (> 0: engaged).
  g[0] = -y_v;
  g[1] = -lash - x[kYa];
  g[2] = x[kYa] - p.geometry.stroke_max_m;
  g[3] = lumped ? -1.0 : x[kYa] - x[kYv] - lash;
  // Friction: leaving or entering the stick band.
  g[4] = std::abs(x[kVa]) - p.bodies.actuator_friction.stick_velocity_m_s;
  g[5] = lumped ? -1.0 : std::abs(v_v) - p.bodies.valve_train_friction.stick_velocity_m_s;
  // Proportional valve: the zero-lap crossing between the two edges, and the spool stops.
  if (p.valve_kind == ValveKind::kProportional) {
    g[6] = std::clamp(x[kSpoolX], -1.0, 1.0) + p.proportional_valve.zero_offset;
    g[7] = std::abs(x[kSpoolX]) - 1.0;
  } else {
    g[6] = g[7] = -1.0;
  }
  // Chamber A reaching the vapour floor (cavitation): its rate is clamped there.
  g[8] = x[kPa] - plant_.FloorPressurePa();
}

double RosenbrockIntegrator::SwitchFraction(const StateVector& a, const StateVector& b,
                                            double h) const {
  double ga[kSwitchCount], gb[kSwitchCount];
  SwitchingFunctions(a, ga);
  SwitchingFunctions(b, gb);
  double fraction = 1.0;
  for (int i = 0; i < kSwitchCount; ++i) {
    // A sign change with more than the tolerated overshoot at the step end: aim the end at half
    // that overshoot past the switch, along the straight line between the two states. (Tested
    // first: most steps cross nothing, and the conditions below only exclude.)
    const double tol = switch_tolerance_[i];
    const bool crossed_up = ga[i] <= 0.0 && gb[i] > tol;
    const bool crossed_down = ga[i] >= 0.0 && gb[i] < -tol;
    if (!crossed_up && !crossed_down) continue;
    // Contacts are located only when they close or open at speed (an impact or a lift-off);
    // a contact that creeps through zero under a slowly changing load (the resting valve train
    // under the firing pressure) has a continuous force and is stepped over.
    if (i < 4 && std::abs(gb[i] - ga[i]) < options_.event_contact_speed_m_s * h) continue;
    // Friction branches matter while the valve is off its seat (the dwell, the stop before
    // landing); on the seat the bodies only creep by micrometres of contact deflection.
    if ((i == 4 || i == 5) && !(ValveOffSeat(a) && ValveOffSeat(b))) continue;
    const double target = crossed_up ? 0.5 * tol : -0.5 * tol;
    fraction = std::min(fraction, (target - ga[i]) / (gb[i] - ga[i]));
  }
  return fraction;
}

double RosenbrockIntegrator::ErrorNorm(const StateVector& y0, const StateVector& y1,
                                       const StateVector& err) const {
  double worst = 0.0;
  const double rel = options_.relative_tolerance;
  // While the valve train is held on its seat, both bodies sit on stiff contacts (seat, yoke,
  // inner stop) and move by micrometres of their deflection; their velocities there chatter
  // between the stick and breakaway branches of the friction law (a sliding mode of the model)
  // without consequence, so only the positions are controlled.
  const bool seated = !ValveOffSeat(y0) && !ValveOffSeat(y1);
  // Likewise a body inside its friction stick band at both ends of the step: its velocity is
  // the stick law's restoring transient (tau = stick_restoring_time_s) around zero; the position
  // it leaves behind is controlled.
  const PlantParams& p = plant_.params();
  const double band_a = p.bodies.actuator_friction.stick_velocity_m_s;
  const double band_v = p.bodies.valve_train_friction.stick_velocity_m_s;
  const bool stuck_a = std::abs(y0[kVa]) < band_a && std::abs(y1[kVa]) < band_a;
  const bool stuck_v = std::abs(y0[kVv]) < band_v && std::abs(y1[kVv]) < band_v;
  for (int i = 0; i < kD; ++i) {
    if (seated && (i == kVv || i == kVa)) continue;
    if ((i == kVa && stuck_a) || (i == kVv && stuck_v)) continue;
    const double scale = scale_abs_[i] + rel * std::max(std::abs(y0[i]), std::abs(y1[i]));
    worst = std::max(worst, std::abs(err[i]) / scale);
  }
  return worst;
}

bool RosenbrockIntegrator::StateWithinLimits(const StateVector& x) const {
  // The conditions of CheckState: every entry finite, no pressure above the limit (NaN fails
  // both comparisons through the sum).
  if (!std::isfinite(x.sum())) return false;
  for (int i : kPressureRows) {
    if (!(x[i] <= max_pressure_pa_)) return false;
  }
  return true;
}

bool RosenbrockIntegrator::ValveOffSeat(const StateVector& x) const {
  const PlantParams& p = plant_.params();
  const double y_v = p.mode == PlantMode::kLumped ? x[kYa] - p.geometry.lash_m : x[kYv];
  return y_v > -options_.seat_hold_penetration_m;
}

bool RosenbrockIntegrator::StickApproach(const StateVector& x, const StateVector& f,
                                         double h) const {
  if (!ValveOffSeat(x)) return false;
  const PlantParams& p = plant_.params();
  const bool lumped = p.mode == PlantMode::kLumped;
  const double k = options_.stick_approach_band_factor;
  // Approaching: slowing down, and at this deceleration inside the band within two steps.
  auto approaching = [&](double v, double a, double band) {
    const double speed = std::abs(v);
    return speed >= band && speed < k * band && v * a < 0.0 && speed - band < 2.0 * h * std::abs(a);
  };
  return approaching(x[kVa], f[kVa], p.bodies.actuator_friction.stick_velocity_m_s) ||
         approaching(lumped ? x[kVa] : x[kVv], lumped ? f[kVa] : f[kVv],
                     p.bodies.valve_train_friction.stick_velocity_m_s);
}

double RosenbrockIntegrator::StickSwitchFraction(const StateVector& a,
                                                 const PlantEvaluation<double>& ea,
                                                 const StateVector& b,
                                                 const PlantEvaluation<double>& eb) const {
  // Inside its stick band a body either sticks (|f_applied| < F_s) or breaks away; the friction
  // law has a kink where |f_applied| = F_s. Located on the applied force, linearly between the
  // step start and the last stage (at t + h, within one stage increment of the step end).
  // Valve held on its seat: the bodies only creep by contact deflection, nothing is located.
  if (!ValveOffSeat(a) || !ValveOffSeat(b)) return 1.0;
  const PlantParams& p = plant_.params();
  const bool lumped = p.mode == PlantMode::kLumped;
  const double fs_a =
      lumped ? p.bodies.actuator_friction.stiction_n + p.bodies.valve_train_friction.stiction_n
             : p.bodies.actuator_friction.stiction_n;
  const double band_a = p.bodies.actuator_friction.stick_velocity_m_s;
  const double fs_v = p.bodies.valve_train_friction.stiction_n;
  const double band_v = p.bodies.valve_train_friction.stick_velocity_m_s;
  double fraction = 1.0;
  auto check = [&](double va, double vb, double band, double fa, double fb, double fs) {
    if (std::abs(va) >= band || std::abs(vb) >= band) return;
    const double ga = std::abs(fa) - fs, gb = std::abs(fb) - fs;
    const double tol = options_.event_force_n;
    const double target = gb > 0.0 ? 0.5 * tol : -0.5 * tol;
    if ((ga <= 0.0 && gb > tol) || (ga >= 0.0 && gb < -tol)) {
      fraction = std::min(fraction, (target - ga) / (gb - ga));
    }
  };
  // A body held by a stiff contact (seat, end stop) is not held by its friction: the applied
  // force there swings with micrometres of contact deflection, and locating each swing through
  // the stiction would only chop the step.
  const bool actuator_on_stop = ea.inner_stop.force > 0.0 || ea.outer_stop.force > 0.0 ||
                                eb.inner_stop.force > 0.0 || eb.outer_stop.force > 0.0 ||
                                (lumped && (ea.seat.force > 0.0 || eb.seat.force > 0.0));
  const bool valve_on_seat = ea.seat.force > 0.0 || eb.seat.force > 0.0;
  if (!actuator_on_stop) check(a[kVa], b[kVa], band_a, ea.f_applied_a_n, eb.f_applied_a_n, fs_a);
  if (!lumped && !valve_on_seat) {
    check(a[kVv], b[kVv], band_v, ea.f_applied_v_n, eb.f_applied_v_n, fs_v);
  }
  return fraction;
}

void RosenbrockIntegrator::TryStep(const Tableau& tb, const WMatrix& w, double t, double h,
                                   const PlantInput& u, const StateVector& x, const StateVector& f0,
                                   StateVector* next, StateVector* err) {
  const double gh = tb.gamma * h;
  // The derivative reads only the dynamic states (y_a .. spool_v): the stages, their arguments
  // and the error estimate are formed on those. The energy accumulators (two thirds of the
  // vector) have zero rows in J, so their stage increments are gh times the plain rates plus
  // the couplings, and their step is the quadrature y + h sum b_i f_i(Y_i) with the method's
  // weights b (Tableau::b): the same sum in the transformed form, formed once per step.
  StateVector y = x, r;
  AccumulatorVector acc = AccumulatorVector::Zero();
  for (int i = 0; i < tb.stages; ++i) {
    // r = f(t + c_i h, x + sum a_ij u_j) + sum (C_ij / h) u_j
    DynamicVector ri;
    if (i == 0) {
      ri = f0.head<kD>();
      acc = tb.b[0] * f0.tail<kA>();
    } else {
      y.head<kD>() = x.head<kD>();
      for (int j = 0; j < i; ++j) y.head<kD>() += tb.a[i][j] * stage_u_[j];
      plant_.Derivative(t + tb.c[i] * h, y, u, &r, &last_stage_eval_);
      ++stats_.derivative_calls;
      ri = r.head<kD>();
      for (int j = 0; j < i; ++j) ri += (tb.c_coupling[i][j] / h) * stage_u_[j];
      acc += tb.b[i] * r.tail<kA>();
    }
    // u_i = gamma h (I - gamma h J)^-1 r on the implicit states, gamma h r on the others.
    DynamicVector& ui = stage_u_[i];
    ui = gh * ri;
    double b[kN];
    for (int k = 0; k < kN; ++k) b[k] = ui[kImplicitStates[k]];
    Solve(w, b);
    for (int k = 0; k < kN; ++k) ui[kImplicitStates[k]] = b[k];
  }
  next->head<kD>() = x.head<kD>();
  next->tail<kA>() = x.tail<kA>() + h * acc;
  // (ErrorNorm and the filter read the dynamic states of err only.)
  err->head<kD>() = tb.e[0] * stage_u_[0];
  next->head<kD>() += tb.m[0] * stage_u_[0];
  for (int i = 1; i < tb.stages; ++i) {
    next->head<kD>() += tb.m[i] * stage_u_[i];
    err->head<kD>() += tb.e[i] * stage_u_[i];
  }
}

double RosenbrockIntegrator::Attempt(const Tableau& tb, WMatrix* w, double t, double h,
                                     const PlantInput& u, const StateVector& x,
                                     const StateVector& f0, StateVector* next) {
  Factorize(tb, h, w);
  StateVector err;
  TryStep(tb, *w, t, h, u, x, f0, next, &err);
  // Filter the estimate through (I - gamma h J)^-1 (Shampine): the raw difference of the two
  // solutions carries the stiff, strongly damped components at full size and would hold the
  // step where nothing inaccurate happens.
  double b[kN];
  for (int k = 0; k < kN; ++k) b[k] = err[kImplicitStates[k]];
  Solve(*w, b);
  for (int k = 0; k < kN; ++k) err[kImplicitStates[k]] = b[k];
  const double norm = ErrorNorm(x, *next, err);
  return std::isfinite(norm) ? norm : 1e10;
}

IntegrationReport RosenbrockIntegrator::Advance(double t, double t_end, const PlantInput& u,
                                                StateVector* x, StepObserver* observer) {
  IntegrationReport report;
  report.t_s = t;
  if (!(t_end > t)) return report;
  StateVector f0, next;
  PlantEvaluation<double> eval0;
  const double exponent = -1.0 / (tableau_.embedded_order + 1.0);
  double tc = t;
  while (tc < t_end) {
    const double h_proposed = std::min(h_next_, options_.max_step_s);
    double h = h_proposed;
    const double left = t_end - tc;
    // Land exactly on t_end in equal steps, each at most kStretch times the proposal (halving
    // the rest after a full step took three steps for 2.03 proposals).
    if (h >= left * (1.0 - 1e-12)) {
      h = left;
    } else {
      h = left / std::ceil(left / (kStretch * h_proposed));
    }
    const bool cut_to_end = h < h_proposed;
    // A free body slowing into its stick band stops where its velocity says: resolve the last
    // part of the approach finely (where it sticks sets the dwell's force balance).
    plant_.Derivative(tc, *x, u, &f0, &eval0);
    ++stats_.derivative_calls;
    if (h > options_.stick_approach_step_s && StickApproach(*x, f0, h)) {
      h = options_.stick_approach_step_s;
    }
    const std::uint32_t active = ActiveSet(tc, *x, u, eval0);
    if (!jacobian_valid_ || jacobian_age_ >= options_.jacobian_max_age_steps ||
        active != jacobian_active_set_) {
      EvaluateJacobian(tc, *x, u, active);
    }
    bool fresh_after_reject = false;
    bool shortened = false;
    // A quiet step: the valve held on its seat and the step set by the segment end, not by the
    // error. ROS2 (two stages) is tried first; its own error test and the switch check decide,
    // else the step is redone with the full method.
    // (The segment is compared with a tolerance: t_end - tc of a 200 us control period is
    // often one ulp above 200 us, which would send every other quiet segment to the full method.)
    bool quiet = false;
    if (options_.quiet_steps && h == left && h_proposed >= left * (1.0 - 1e-9) &&
        !ValveOffSeat(*x)) {
      const double norm = Attempt(quiet_tableau_, &w_quiet_, tc, h, u, *x, f0, &next);
      quiet = norm <= 1.0 && SwitchFraction(*x, next, h) >= 1.0;
      if (quiet) ++stats_.quiet_steps;
    }
    while (!quiet) {
      const double norm = Attempt(tableau_, &w_, tc, h, u, *x, f0, &next);
      if (norm <= 1.0) {
        // A branch of the model switches inside the step (contact onset or release, stick
        // band, spool crossing zero or reaching a stop): end the step just past the switch, so
        // that no step integrates across a kink of the right-hand side.
        if (h > options_.min_event_step_s) {
          double fraction = SwitchFraction(*x, next, h);
          if (tableau_.c[tableau_.stages - 1] == 1.0) {
            fraction = std::min(fraction, StickSwitchFraction(*x, eval0, next, last_stage_eval_));
          }
          const double h_event = std::max(options_.min_event_step_s, fraction * h);
          if (fraction < 1.0 && h_event < 0.999 * h) {
            h = h_event;
            shortened = true;
            ++stats_.event_steps;
            continue;
          }
        }
        const double grow = norm > 0.0 ? 0.9 * std::pow(norm, exponent) : 2.0;
        if (!shortened) {
          double factor = std::clamp(grow, 0.2, 2.0);
          // Gustafsson's predictive controller (Hairer & Wanner IV.8, as in RADAU5) between two
          // error-limited steps: a growing error shrinks the next step before it is rejected.
          if (!cut_to_end && last_error_limited_h_ > 0.0) {
            const double e = std::max(norm, 1e-10);
            const double predicted = 0.9 * (h / last_error_limited_h_) *
                                     std::pow(e * e / last_error_limited_norm_, exponent);
            factor = std::min(factor, std::clamp(predicted, 0.2, 2.0));
          }
          if (!cut_to_end) {
            last_error_limited_h_ = h;
            last_error_limited_norm_ = std::max(norm, 1e-2);
          }
          h_next_ = std::clamp(h * factor, options_.min_step_s, options_.max_step_s);
          // A step cut short to land on t_end keeps the proposal it was cut from.
          if (cut_to_end && grow >= 1.0) h_next_ = std::max(h_next_, h_proposed);
        }
        break;
      }
      ++stats_.rejected_steps;
      shortened = true;
      last_error_limited_h_ = 0.0;
      // A stale Jacobian is the usual cause of a failed stiff step: refresh it once.
      if (jacobian_age_ > 0 && !fresh_after_reject) {
        EvaluateJacobian(tc, *x, u, active);
        fresh_after_reject = true;
      }
      h *= std::clamp(0.9 * std::pow(norm, exponent), 0.1, 0.5);
      h_next_ = h;
      if (h < options_.min_step_s) {
        report.status = IntegrationStatus::kStepTooSmall;
        report.t_s = tc;
        report.state_index = kYa;
        report.value = h;
        report.state = *x;
        return report;
      }
    }
    ClampToPhysicalLimits(plant_, &next);
    const double t_next = h == left ? t_end : tc + h;
    // The full report (with a copy of the state) only for a state that fails the check.
    if (!StateWithinLimits(next)) {
      report = CheckState(t_next, next, max_pressure_pa_);
      if (!report.ok()) return report;
    }
    *x = next;
    tc = t_next;
    ++jacobian_age_;
    ++stats_.steps;
    if (observer != nullptr) observer->OnStep(tc, *x);
  }
  report.t_s = t_end;
  return report;
}

}  // namespace digihyd
