#include "plant/linear_analysis.h"

#include <cmath>
#include <complex>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>

#include "core/config.h"
#include "core/csv.h"

namespace digihyd {
namespace {

constexpr double kPi = units::kPi;

double Db(std::complex<double> g) { return 20.0 * std::log10(std::abs(g)); }
double Deg(std::complex<double> g) { return std::arg(g) * 180.0 / kPi; }
double RadS(double f_hz) { return 2.0 * kPi * f_hz; }

std::string SourceDir() {
  const char* dir = std::getenv("DIGIHYD_SOURCE_DIR");
  return dir != nullptr ? dir : ".";
}

TEST(LinearAnalysisTest, EquilibriumPressureBalancesTheForces) {
  LinearModelParams p;
  p.equilibrium_position_m = 0.004;
  const LinearActuatorModel m = BuildStateSpace(p);
  // p_Ae A_A = F_pre + k_s y_e + p_P A_B
  const double forces = m.equilibrium_pressure_a_pa * p.area_a_m2 - p.spring_preload_n -
                        p.spring_rate_n_per_m * p.equilibrium_position_m -
                        p.supply_pressure_pa * p.area_b_m2;
  EXPECT_NEAR(forces, 0.0, 1e-9);
  EXPECT_NEAR(m.equilibrium_volume_a_m3, p.dead_volume_a_m3 + p.area_a_m2 * 0.004, 1e-15);
  // At y_e = 0 (§7): (2000 + 25e6*9.1e-5) / 7.1e-4 = 6.0211 MPa.
  EXPECT_NEAR(BuildStateSpace(LinearModelParams{}).equilibrium_pressure_a_pa, 6.02113e6, 10.0);
}

TEST(LinearAnalysisTest, NaturalFrequencyFromEigenvaluesMatchesClosedForm) {
  for (double y_e : {0.0, 0.005, 0.015}) {
    LinearModelParams p;
    p.equilibrium_position_m = y_e;
    const LinearAnalysisResult r = AnalyzeLinearModel(p);
    const double v = p.dead_volume_a_m3 + p.area_a_m2 * y_e;
    const double w = std::sqrt(p.bulk_modulus_pa * p.area_a_m2 * p.area_a_m2 / (v * p.mass_kg) +
                               p.spring_rate_n_per_m / p.mass_kg);
    EXPECT_NEAR(r.natural_frequency_hz, w / (2 * kPi), 1e-3 * w / (2 * kPi)) << "y_e " << y_e;
    EXPECT_NEAR(r.natural_frequency_hz, r.natural_frequency_closed_form_hz,
                1e-6 * r.natural_frequency_hz);
    // Damping ratio of the pair: r/(2 m w).
    EXPECT_NEAR(r.hydraulic_damping_ratio, p.viscous_damping_n_per_m_s / (2 * p.mass_kg * w), 1e-6);
  }
  // The stiffer the oil column (less volume), the higher the frequency.
  LinearModelParams low;
  low.equilibrium_position_m = 0.015;
  EXPECT_GT(AnalyzeLinearModel(LinearModelParams{}).natural_frequency_hz,
            AnalyzeLinearModel(low).natural_frequency_hz);
}

TEST(LinearAnalysisTest, ActuatorResponseMatchesTransferFunction) {
  // Check of the complex solve against the transfer function of the 3-state model,
  //   G(s) = b3 (A_A/m) / (s (s^2 + r/m s + k/m + A_A c/m)),  c = A_A B/V.
  const LinearModelParams p;
  const LinearActuatorModel m = BuildStateSpace(p);
  const double b3 = m.actuator.b(2);
  const double c = p.area_a_m2 * p.bulk_modulus_pa / m.equilibrium_volume_a_m3;
  const double wv = p.spool_natural_frequency_rad_s;
  for (double f : {1.0, 25.0, 150.0, 349.0, 1000.0}) {
    const std::complex<double> s(0.0, RadS(f));
    const std::complex<double> g =
        b3 * p.area_a_m2 / p.mass_kg /
        (s * (s * s + p.viscous_damping_n_per_m_s / p.mass_kg * s +
              p.spring_rate_n_per_m / p.mass_kg + p.area_a_m2 * c / p.mass_kg));
    const std::complex<double> spool =
        wv * wv / (s * s + 2 * p.spool_damping_ratio * wv * s + wv * wv);
    EXPECT_LT(std::abs(m.actuator.Response(RadS(f)) - g), 1e-9 * std::abs(g)) << f;
    EXPECT_LT(std::abs(m.open_loop.Response(RadS(f)) - g * spool), 1e-9 * std::abs(g * spool)) << f;
  }
}

TEST(LinearAnalysisTest, VelocityGainIsFlowGainOverArea) {
  // lim s->0 s G(s) = K_q A_A / (A_A^2 + k V / B), K_q = K_vPA sqrt(p_P - p_Ae).
  const LinearModelParams p;
  const LinearAnalysisResult r = AnalyzeLinearModel(p);
  const double kq = p.flow_coefficient_m3s_per_sqrt_pa *
                    std::sqrt(p.supply_pressure_pa - r.model.equilibrium_pressure_a_pa);
  const double expected =
      kq * p.area_a_m2 /
      (p.area_a_m2 * p.area_a_m2 + p.spring_rate_n_per_m * p.dead_volume_a_m3 / p.bulk_modulus_pa);
  EXPECT_NEAR(r.velocity_gain_m_s, expected, 1e-6 * expected);
}

// The nonlinear plant in lumped mode, differenced at an equilibrium off the seat, reproduces
// the analytic matrices of §7 (ehva-model.md §2: "Lumped mode ... must reproduce the linear
// model of section 7").
TEST(LinearAnalysisTest, NumericalLinearizationOfLumpedPlantMatchesAnalyticMatrices) {
  for (double y_e : {0.001, 0.008}) {
    LinearModelParams p;
    p.equilibrium_position_m = y_e;
    const LinearActuatorModel m = BuildStateSpace(p);
    const NumericalLinearization lin = LinearizeLumpedPlant(p);
    const Eigen::MatrixXd& a = m.open_loop.a;
    const Eigen::VectorXd& b = m.open_loop.b;
    // The equilibrium is one: the derivative vanishes there (relative to each row's scale).
    for (int i = 0; i < 5; ++i) {
      const double row_scale = a.row(i).cwiseAbs().maxCoeff();
      EXPECT_LT(std::abs(lin.residual[i]), 1e-9 * row_scale) << "row " << i;
    }
    for (int i = 0; i < 5; ++i) {
      // Entries that are zero analytically must be zero against the row's largest entry times
      // that column's scale; nonzero ones must agree to 1e-5 relative.
      for (int j = 0; j < 5; ++j) {
        if (a(i, j) != 0.0) {
          EXPECT_NEAR(lin.a(i, j), a(i, j), 1e-5 * std::abs(a(i, j)))
              << "A(" << i << "," << j << ") at y_e " << y_e;
        } else {
          const double scale =
              a.row(i).cwiseAbs().maxCoeff() * std::max(1.0, a.col(j).cwiseAbs().maxCoeff());
          EXPECT_LT(std::abs(lin.a(i, j)), 1e-9 * scale)
              << "A(" << i << "," << j << ") at y_e " << y_e;
        }
      }
      if (b(i) != 0.0) {
        EXPECT_NEAR(lin.b(i), b(i), 1e-6 * std::abs(b(i))) << "B(" << i << ")";
      } else {
        EXPECT_EQ(lin.b(i), 0.0) << "B(" << i << ")";
      }
    }
  }
  LinearModelParams on_seat;  // y_e = 0: the seat would enter the differences
  EXPECT_THROW(LinearizeLumpedPlant(on_seat), InputError);
}

TEST(LinearAnalysisTest, KpLeavesSixDecibelGainMargin) {
  const LinearAnalysisResult r = AnalyzeLinearModel(LinearModelParams{});
  // Recomputed from the loop at kp_6db, and from the open-loop response at the crossover.
  LinearAnalysisOptions options;
  const LoopMargins m = ComputeLoopMargins(r.model.open_loop, r.kp, options);
  EXPECT_NEAR(m.gain_margin_db, 6.0, 1e-6);
  EXPECT_NEAR(m.phase_crossover_hz, r.phase_crossover_hz, 1e-9 * r.phase_crossover_hz);
  const std::complex<double> l = r.kp * r.model.open_loop.Response(RadS(r.phase_crossover_hz));
  EXPECT_NEAR(Db(l), -6.0, 1e-6);
  EXPECT_NEAR(std::abs(Deg(l)), 180.0, 1e-6);  // on the negative real axis
  EXPECT_LT(l.real(), 0.0);
  // The -180 deg crossing is the spool's: just below its 200 Hz corner (where the spool alone
  // gives -90 deg, on top of the integrator's -90 deg, and the actuator resonance adds a few).
  EXPECT_GT(r.phase_crossover_hz, 150.0);
  EXPECT_LT(r.phase_crossover_hz, 200.0);
  // Gain margin means what it says: kp_6db times 10^(6/20) is the stability limit; the closed
  // loop eigenvalues cross into the right half plane there.
  const double limit = r.kp * std::pow(10.0, 6.0 / 20.0);
  auto max_real = [&](double gain) {
    Eigen::EigenSolver<Eigen::MatrixXd> eig(CloseLoop(r.model.open_loop, gain).a);
    return eig.eigenvalues().real().maxCoeff();
  };
  EXPECT_LT(max_real(0.99 * limit), 0.0);
  EXPECT_GT(max_real(1.01 * limit), 0.0);
}

TEST(LinearAnalysisTest, PhaseMarginIsPositiveAndClosedLoopStable) {
  const LinearAnalysisResult r = AnalyzeLinearModel(LinearModelParams{});
  EXPECT_GT(r.kp_margins.phase_margin_deg, 30.0);
  EXPECT_LT(r.kp_margins.phase_margin_deg, 90.0);
  ASSERT_FALSE(r.kp_margins.gain_crossovers.empty());
  const GainCrossover& first = r.kp_margins.gain_crossovers.front();
  EXPECT_TRUE(first.falling);
  const std::complex<double> l = r.kp * r.model.open_loop.Response(RadS(first.frequency_hz));
  EXPECT_NEAR(std::abs(l), 1.0, 1e-9);
  EXPECT_NEAR(180.0 + Deg(l), r.kp_margins.phase_margin_deg, 1e-6);
  // The gain crossover lies below the phase crossover.
  EXPECT_LT(r.kp_margins.gain_crossover_hz, r.phase_crossover_hz);
  EXPECT_TRUE(r.closed_loop_stable);
  for (Eigen::Index i = 0; i < r.closed_loop_eigenvalues.size(); ++i) {
    EXPECT_LT(r.closed_loop_eigenvalues[i].real(), 0.0);
  }
}

TEST(LinearAnalysisTest, ClosedLoopHasUnitGainAtZeroFrequency) {
  const LinearAnalysisResult r = AnalyzeLinearModel(LinearModelParams{});
  const SisoStateSpace cl = CloseLoop(r.model.open_loop, r.kp);
  const std::complex<double> t0 = cl.Response(0.0);
  EXPECT_NEAR(t0.real(), 1.0, 1e-9);  // type 1: the actuator integrates the flow
  EXPECT_NEAR(t0.imag(), 0.0, 1e-12);
  EXPECT_NEAR(r.closed_loop_dc_gain_db, 0.0, 1e-8);
}

TEST(LinearAnalysisTest, ClosedLoopEqualsLOverOnePlusLAndDelayMatchesPhase) {
  const LinearAnalysisResult r = AnalyzeLinearModel(LinearModelParams{});
  const SisoStateSpace cl = CloseLoop(r.model.open_loop, r.kp);
  for (double f : {25.0, 100.0, r.closed_loop_bandwidth_hz}) {
    const std::complex<double> l = r.kp * r.model.open_loop.Response(RadS(f));
    const std::complex<double> t = cl.Response(RadS(f));
    EXPECT_LT(std::abs(t - l / (1.0 + l)), 1e-9 * std::abs(t)) << f;
  }
  const double f = r.options.evaluation_frequency_hz;
  EXPECT_EQ(f, 25.0);
  const std::complex<double> t25 = cl.Response(RadS(f));
  EXPECT_NEAR(r.closed_loop_phase_deg_at_eval, Deg(t25), 1e-9);
  EXPECT_NEAR(r.closed_loop_gain_db_at_eval, Db(t25), 1e-9);
  EXPECT_NEAR(r.closed_loop_delay_s_at_eval, -r.closed_loop_phase_deg_at_eval / (360.0 * f), 1e-15);
  // A lag (phase < 0) is a positive delay, of the order of the inverse velocity-loop gain.
  EXPECT_LT(r.closed_loop_phase_deg_at_eval, 0.0);
  EXPECT_GT(r.closed_loop_delay_s_at_eval, 0.5 / (r.kp * r.velocity_gain_m_s));
  EXPECT_LT(r.closed_loop_delay_s_at_eval, 2.0 / (r.kp * r.velocity_gain_m_s));
  // -3 dB bandwidth: |T| there is -3 dB and above it everywhere below.
  EXPECT_NEAR(Db(cl.Response(RadS(r.closed_loop_bandwidth_hz))), -3.0, 1e-6);
  for (double g = 0.1; g < r.closed_loop_bandwidth_hz * 0.999; g *= 1.05) {
    EXPECT_GT(Db(cl.Response(RadS(g))), -3.0) << g;
  }
  EXPECT_GT(r.closed_loop_bandwidth_hz, r.kp_margins.gain_crossover_hz);
}

TEST(LinearAnalysisTest, NoEquilibriumIsAnInputError) {
  LinearModelParams p;
  p.spring_preload_n = 20000.0;  // p_Ae above the supply: P->A flow cannot hold the valve
  EXPECT_THROW(BuildStateSpace(p), InputError);
  LinearModelParams q;
  q.mass_kg = 0.0;
  EXPECT_THROW(BuildStateSpace(q), InputError);
}

TEST(LinearAnalysisTest, BodeDataIsWrittenAsCsv) {
  const LinearAnalysisResult r = AnalyzeLinearModel(LinearModelParams{});
  LinearAnalysisOptions o;
  o.min_frequency_hz = 1.0;
  o.max_frequency_hz = 1000.0;
  o.evaluation_frequency_hz = 25.0;
  o.points_per_decade = 50;
  const BodeData bode = ComputeBode(r.model.open_loop, r.kp, o);
  ASSERT_EQ(bode.frequency_hz.size(), 151u);
  // Integrator: -20 dB/decade and -90 deg well below the spool and actuator corners.
  EXPECT_NEAR(bode.magnitude_db[50] - bode.magnitude_db[0], -20.0, 0.1);
  EXPECT_NEAR(bode.phase_deg[0], -90.0, 1.0);
  // Phase is continuous (unwrapped) and falls monotonically past -180.
  for (std::size_t i = 1; i < bode.phase_deg.size(); ++i) {
    EXPECT_LT(bode.phase_deg[i], bode.phase_deg[i - 1]);
  }
  EXPECT_LT(bode.phase_deg.back(), -270.0);

  const std::string path =
      (std::filesystem::temp_directory_path() / "digihyd_linear_bode_test.csv").string();
  WriteBodeCsv(path, bode, {"test"});
  const CsvTable t = ReadCsvFile(path);
  std::filesystem::remove(path);
  ASSERT_EQ(t.rows.size(), bode.frequency_hz.size());
  EXPECT_EQ(t.ColumnIndex("frequency_hz"), 0);
  EXPECT_EQ(t.ColumnIndex("magnitude_db"), 1);
  EXPECT_EQ(t.ColumnIndex("phase_deg"), 2);
  EXPECT_NEAR(t.rows[75][1], bode.magnitude_db[75], 1e-6);
}

TEST(LinearAnalysisTest, ShippedConfigIsTheSection7Set) {
  const ConfigNode root = ConfigNode::LoadFile(SourceDir() + "/configs/thesis-linear.yaml");
  const ConfigNode linear = root.Section("linear");
  const LinearModelParams p = LoadLinearModelParams(linear);
  const LinearAnalysisOptions o = LoadLinearAnalysisOptions(linear);
  EXPECT_NO_THROW(root.Finish());
  const LinearModelParams d;
  EXPECT_NEAR(p.flow_coefficient_m3s_per_sqrt_pa, 1.67e-3 / std::sqrt(3.5e6), 1e-15);
  EXPECT_DOUBLE_EQ(p.mass_kg, 2.7);
  EXPECT_DOUBLE_EQ(p.bulk_modulus_pa, 1.2e9);
  EXPECT_DOUBLE_EQ(p.spring_rate_n_per_m, 1.2e5);
  EXPECT_NEAR(p.dead_volume_a_m3, 4.7e-5, 1e-18);
  EXPECT_DOUBLE_EQ(p.viscous_damping_n_per_m_s, 330.0);
  EXPECT_DOUBLE_EQ(p.area_a_m2, 7.1e-4);
  EXPECT_DOUBLE_EQ(p.spring_preload_n, 2000.0);
  EXPECT_DOUBLE_EQ(p.area_b_m2, 9.1e-5);
  EXPECT_DOUBLE_EQ(p.supply_pressure_pa, 25e6);
  EXPECT_NEAR(p.spool_natural_frequency_rad_s, 2 * kPi * 200.0, 1e-9);
  EXPECT_DOUBLE_EQ(p.spool_damping_ratio, 0.5);
  EXPECT_DOUBLE_EQ(p.equilibrium_position_m, 0.0);
  EXPECT_NEAR(p.flow_coefficient_m3s_per_sqrt_pa, d.flow_coefficient_m3s_per_sqrt_pa, 1e-18);
  EXPECT_DOUBLE_EQ(o.target_gain_margin_db, 6.0);
  EXPECT_DOUBLE_EQ(o.evaluation_frequency_hz, 25.0);
}

TEST(LinearAnalysisTest, ConfigErrorsNameTheKey) {
  {
    const ConfigNode root = ConfigNode::FromString(
        "linear:\n  mass_kg: 3.0\n  spring_stiffness_n_per_mm: \"150 N/mm\"\n  "
        "supply_pressure_mpa: "
        "\"250 bar\"\n");
    const LinearModelParams p = LoadLinearModelParams(root.Section("linear"));
    LoadLinearAnalysisOptions(root.Section("linear"));
    root.Finish();
    EXPECT_DOUBLE_EQ(p.mass_kg, 3.0);
    EXPECT_DOUBLE_EQ(p.spring_rate_n_per_m, 1.5e5);
    EXPECT_DOUBLE_EQ(p.supply_pressure_pa, 25e6);
  }
  {
    const ConfigNode root = ConfigNode::FromString("linear:\n  mass_kgg: 3.0\n", "bad.yaml");
    LoadLinearModelParams(root.Section("linear"));
    LoadLinearAnalysisOptions(root.Section("linear"));
    try {
      root.Finish();
      FAIL() << "unknown key accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.line(), 2);
      EXPECT_NE(std::string(e.what()).find("mass_kgg"), std::string::npos) << e.what();
    }
  }
  {
    const ConfigNode root =
        ConfigNode::FromString("linear:\n  mass_kg: 2\n  spring_preload_n: 30000\n", "eq.yaml");
    try {
      LoadLinearModelParams(root.Section("linear"));
      FAIL() << "no equilibrium accepted";
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.line(), 3);
      EXPECT_EQ(e.key(), "linear.spring_preload_n");
    }
  }
  {
    const ConfigNode root = ConfigNode::FromString("linear:\n  mass_kg: -1\n", "neg.yaml");
    EXPECT_THROW(LoadLinearModelParams(root.Section("linear")), ConfigError);
  }
  {
    const ConfigNode root = ConfigNode::FromString(
        "linear:\n  analysis:\n    min_frequency_hz: 10\n    max_frequency_hz: 5\n");
    EXPECT_THROW(LoadLinearAnalysisOptions(root.Section("linear")), ConfigError);
  }
}

}  // namespace
}  // namespace digihyd
