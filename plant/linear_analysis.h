#pragma once
// Linear model "thesis-linear" of the EHVA (ehva-model.md §7) and the loop analyses engineers
// do with it: hydraulic natural frequency, open-loop margins, the P gain for 6 dB gain margin,
// and the closed-loop bandwidth and lag at the lift-curve fundamental.
//
// Actuator, lumped (m_vt = m_a + m_v), linearized at y = y_e, v = 0, p_A = p_Ae, in deviation
// variables, states [y, v, p_A], input spool position x_v:
//
//   d/dt [y; v; p_A] = [[0, 1, 0],
//                       [-k_s/m_vt, -r_vt/m_vt, A_A/m_vt],
//                       [0, -A_A*B_eff/V_Ae, 0]] [y; v; p_A]
//                    + [0; 0; B_eff*K_vPA*sqrt(p_P - p_Ae)/V_Ae] x_v,    V_Ae = V_A0 + A_A*y_e
//
//   p_Ae = (F_pre + k_s*y_e + p_B*A_B) / A_A   with p_B = p_P (chamber B at the rail):
//          the chamber pressure at which the forces on the lumped body sum to zero.
//
// Spool in series, second order: x_v'' = w_v^2 (u - x_v) - 2 d_v w_v x_v', u = spool demand.
// The augmented model has states [y, v, p_A, x_v, x_v'] and input u; with P control
// u = Kp*(r - y) its loop transfer function per unit Kp is L1(s) = C (sI - A)^-1 B.
//
// Every number below is computed from the matrices (eigenvalues, complex solves of
// (jwI - A) x = B); the closed form sqrt(B_eff*A_A^2/(V_Ae*m_vt) + k_s/m_vt) is only a check.

#include <complex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/units.h"
#include "plant/plant_params.h"

namespace digihyd {

class ConfigNode;

// §7 parameter table, SI units; defaults are the "thesis-linear" set.
struct LinearModelParams {
  // K_vPA: P->A edge flow coefficient, 1.67e-3 m^3/s at 3.5 MPa (1870.83 = sqrt(3.5e6 Pa)).
  double flow_coefficient_m3s_per_sqrt_pa = 1.67e-3 / 1870.8286933869706;
  double mass_kg = 2.7;                                             // m_vt (actuator + valve train)
  double bulk_modulus_pa = 1.2e9;                                   // B_eff
  double spring_rate_n_per_m = 1.2e5;                               // k_s
  double dead_volume_a_m3 = 4.7e-5;                                 // V_A0
  double viscous_damping_n_per_m_s = 330.0;                         // r_vt
  double area_a_m2 = 7.1e-4;                                        // A_A
  double spring_preload_n = 2000.0;                                 // F_pre
  double area_b_m2 = 9.1e-5;                                        // A_B
  double supply_pressure_pa = 25e6;                                 // p_P (= p_B)
  double spool_natural_frequency_rad_s = 2.0 * units::kPi * 200.0;  // omega_v
  double spool_damping_ratio = 0.5;                                 // delta_v
  double equilibrium_position_m = 0.0;                              // y_e (§7: 0)
};

// Settings of the analyses (not physics).
struct LinearAnalysisOptions {
  double target_gain_margin_db = 6.0;     // the P gain leaves this much gain margin
  double evaluation_frequency_hz = 25.0;  // lift-curve fundamental at 900 rpm (§7)
  double min_frequency_hz = 0.1;          // search and Bode grid
  double max_frequency_hz = 1e4;
  int points_per_decade = 400;  // dense log grid; crossings refined by bisection
};

// Single-input single-output state space (A, B, C, D).
struct SisoStateSpace {
  Eigen::MatrixXd a;
  Eigen::VectorXd b;
  Eigen::RowVectorXd c;
  double d = 0.0;
  int size() const { return static_cast<int>(a.rows()); }
  // G(jw) = C (jwI - A)^-1 B + D by a complex LU solve (no closed form).
  std::complex<double> Response(double omega_rad_s) const;
};

struct LinearActuatorModel {
  double equilibrium_pressure_a_pa = 0.0;  // p_Ae
  double equilibrium_volume_a_m3 = 0.0;    // V_Ae = V_A0 + A_A*y_e
  SisoStateSpace actuator;                 // [y, v, p_A], input x_v, output y
  SisoStateSpace open_loop;  // [y, v, p_A, x_v, x_v'], input spool demand u, output y (per unit Kp)
};

// Throws InputError when the equilibrium does not exist (p_Ae outside (0, p_P)) or a parameter
// is not positive.
LinearActuatorModel BuildStateSpace(const LinearModelParams& params);

// Closed loop of `open_loop` under u = gain*(r - y): A - gain*B*C, B*gain, C.
SisoStateSpace CloseLoop(const SisoStateSpace& open_loop, double gain);

// Margins of the loop gain*L1(jw), found on the dense log grid and refined by bisection.
struct GainCrossover {
  double frequency_hz = 0.0;
  double phase_deg = 0.0;         // unwrapped, continuous from the lowest grid frequency
  double phase_margin_deg = 0.0;  // 180 + phase_deg
  bool falling = true;            // |L| falls through 1 here (false: rises through 1)
};
struct LoopMargins {
  double phase_crossover_hz = 0.0;  // first crossing of -180 deg (unwrapped); NaN if none
  double gain_margin_db = 0.0;      // -20 log10 |gain*L1| there; +inf if no crossing
  // Gain crossovers in rising frequency order; the first falling one is the classical one.
  std::vector<GainCrossover> gain_crossovers;
  double gain_crossover_hz = 0.0;  // first falling crossover; NaN if none
  double phase_margin_deg = 0.0;   // at gain_crossover_hz; NaN if none
};
LoopMargins ComputeLoopMargins(const SisoStateSpace& open_loop, double gain,
                               const LinearAnalysisOptions& options);

// Bode data of gain*G(jw) on the log grid; phase unwrapped from the lowest frequency.
struct BodeData {
  std::vector<double> frequency_hz;
  std::vector<double> magnitude_db;
  std::vector<double> phase_deg;
};
BodeData ComputeBode(const SisoStateSpace& system, double gain,
                     const LinearAnalysisOptions& options);
// CSV with columns frequency_hz, magnitude_db, phase_deg (core/csv.h writer).
void WriteBodeCsv(const std::string& path, const BodeData& bode,
                  const std::vector<std::string>& comment_lines = {});

struct LinearAnalysisResult {
  LinearModelParams params;
  LinearAnalysisOptions options;
  LinearActuatorModel model;

  // Actuator part (3 states): eigenvalues, hydraulic natural frequency and damping from the
  // complex pair; the closed form is the check value.
  Eigen::VectorXcd actuator_eigenvalues;
  double natural_frequency_hz = 0.0;
  double natural_frequency_closed_form_hz = 0.0;  // sqrt(B A^2/(V m) + k/m) / 2pi
  double hydraulic_damping_ratio = 0.0;
  // Velocity gain of the actuator, lim_{w->0} |jw G(jw)| [m/s per unit spool].
  double velocity_gain_m_s = 0.0;

  // Open loop per unit Kp (Kp = 1 spool fraction per metre).
  LoopMargins unit_gain_margins;
  double phase_crossover_hz = 0.0;
  double gain_margin_unit_kp_db = 0.0;

  // P gain that leaves target_gain_margin_db [spool fraction per metre], and its margins.
  double kp = 0.0;
  LoopMargins kp_margins;

  // Closed loop T = Kp L1 / (1 + Kp L1) from the closed-loop matrices.
  Eigen::VectorXcd closed_loop_eigenvalues;
  bool closed_loop_stable = false;
  double closed_loop_dc_gain_db = 0.0;    // |T(0)| (type 1 loop: 0 dB)
  double closed_loop_bandwidth_hz = 0.0;  // first fall below -3 dB
  double closed_loop_peak_db = 0.0;
  double closed_loop_peak_hz = 0.0;
  double closed_loop_gain_db_at_eval = 0.0;  // at evaluation_frequency_hz
  double closed_loop_phase_deg_at_eval = 0.0;
  double closed_loop_delay_s_at_eval = 0.0;  // -phase / (360 f)
};

// Throws InputError if the loop has no phase crossover on the grid (kp undefined).
LinearAnalysisResult AnalyzeLinearModel(const LinearModelParams& params,
                                        const LinearAnalysisOptions& options = {});

// Loaders of the `linear` section (configs/thesis-linear.yaml). They read and validate every
// key of their part; unknown keys are reported by the caller's root.Finish(). All keys are
// optional (defaults = §7); see configs/thesis-linear.yaml for the list.
LinearModelParams LoadLinearModelParams(const ConfigNode& linear_section);
// The `linear.analysis` subsection.
LinearAnalysisOptions LoadLinearAnalysisOptions(const ConfigNode& linear_section);

// The nonlinear plant standing for the linear model: lumped mode (m_a + m_v = m_vt), no
// stiction or Coulomb friction, viscous r_vt, the same K_vPA (rating at 3.5 MPa), B_eff, V_A0,
// A_A, A_B, k_s, F_pre, spool dynamics, supply set pressure p_P with chamber B at the rail, lash
// 0, no gas load (use CylinderPressureTable::NoLoad).
PlantParams LumpedPlantParamsFromLinear(const LinearModelParams& params);

// Numerical linearization of that plant (ActuatorPlant::Derivative) at the equilibrium
// y_a = y_v = y_e, v = 0, p_A = p_Ae, p_B = p_rail = p_P, spool at rest, demand 0, with respect
// to [y_a, v_a, p_A, x_spool, v_spool] and the spool demand (the rigid lumped pair y_v, v_v is
// moved with y_a, v_a). Central differences, except for the spool position: the 3-way valve has
// a kink at x = 0 (P->A for x > 0, A->T for x < 0) and the linear model is the opening (P->A)
// side, so that column is a one-sided forward difference. Needs y_e >= 0.1 mm so that neither
// the seat nor the inner stop (both at y = 0) enters; throws InputError otherwise.
struct NumericalLinearization {
  Eigen::Matrix<double, 5, 5> a;
  Eigen::Matrix<double, 5, 1> b;
  Eigen::Matrix<double, 5, 1> residual;  // the derivative rows at the equilibrium (~0)
};
NumericalLinearization LinearizeLumpedPlant(const LinearModelParams& params);

}  // namespace digihyd
