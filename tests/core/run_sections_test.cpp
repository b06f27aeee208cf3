#include "core/run_sections.h"

#include <gtest/gtest.h>

#include "tests/core/error_message.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace digihyd {
namespace {

using test_support::Contains;
using test_support::ErrorOf;

TEST(RunSectionsTest, EngineDefaultsAndUnits) {
  const ConfigNode root = ConfigNode::FromString(
      "engine:\n  rpm: 720\n  bore_m: 200 mm\n"
      "  valve_clearance_at_tdc_mm: 0.8 cm\n",
      "e.yaml");
  const EngineConfig e = LoadEngineSection(root.Section("engine"));
  EXPECT_DOUBLE_EQ(e.rpm, 720.0);
  EXPECT_NEAR(e.geometry.bore_m, 0.2, 1e-15);
  EXPECT_DOUBLE_EQ(e.geometry.stroke_m, 0.28);
  EXPECT_DOUBLE_EQ(e.geometry.rod_length_m, 0.58);
  EXPECT_NEAR(e.geometry.valve_clearance_at_tdc_m, 0.008, 1e-15);
  EXPECT_NEAR(e.geometry.safety_zone_m, 0.001, 1e-15);
  root.Finish();
  const EngineConfig d = LoadEngineSection(ConfigNode::FromString("", "empty").Section("engine"));
  EXPECT_DOUBLE_EQ(d.rpm, 900.0);
}

TEST(RunSectionsTest, EngineErrorsNameTheKey) {
  std::string msg = ErrorOf([] {
    LoadEngineSection(ConfigNode::FromString("engine:\n  rpm: 0\n", "e.yaml").Section("engine"));
  });
  EXPECT_TRUE(Contains(msg, "e.yaml:2: key 'engine.rpm'")) << msg;
  msg = ErrorOf([] {
    LoadEngineSection(
        ConfigNode::FromString("engine:\n  stroke_m: 0.28\n  rod_length_m: 0.1\n", "e.yaml")
            .Section("engine"));
  });
  EXPECT_TRUE(Contains(msg, "e.yaml:3: key 'engine.rod_length_m'")) << msg;
  EXPECT_TRUE(Contains(msg, "crank radius")) << msg;
}

TEST(RunSectionsTest, ProfileDefaultIsTheW20ExhaustPolynomial) {
  const LiftProfile p = LoadProfileSection(ConfigNode::FromString("", "x").Section("profile"));
  EXPECT_DOUBLE_EQ(p.OpenStartDeg(), 110.0);
  EXPECT_DOUBLE_EQ(p.CloseEndDeg(), 370.0);
  EXPECT_DOUBLE_EQ(p.MaxLiftM(), 0.017);
  EXPECT_NEAR(p.LiftM(150.0), 0.0085, 1e-15);
}

TEST(RunSectionsTest, IntakeProfileAndLoad) {
  const ConfigNode root = ConfigNode::FromString(
      "profile:\n  open_start_deg: 340\n  open_end_deg: 420\n  close_start_deg: 520\n"
      "  close_end_deg: 600\n  max_lift_mm: 17\n"
      "load:\n  kind: generated\n  port_pressure_mpa: 0.9\n  dp_evo_mpa: -0.75\n",
      "intake.yaml");
  const LiftProfile p = LoadProfileSection(root.Section("profile"));
  EXPECT_DOUBLE_EQ(p.OpenStartDeg(), 340.0);
  const CylinderPressureTable load =
      LoadLoadSection(root.Section("load"), EngineGeometry{}, p.OpenStartDeg());
  EXPECT_NEAR(load.DifferentialPa(340.0), -0.75e6, 1e-6);  // opens the valve
  EXPECT_NEAR(load.DifferentialPa(360.0), -0.75e6 * std::exp(-1.0), 100.0);
  root.Finish();
}

TEST(RunSectionsTest, ProfileOrderErrorNamesTheKey) {
  const std::string msg = ErrorOf([] {
    LoadProfileSection(
        ConfigNode::FromString("profile:\n  open_start_deg: 110\n  open_end_deg: 100\n", "p.yaml")
            .Section("profile"));
  });
  EXPECT_TRUE(Contains(msg, "p.yaml:3: key 'profile.open_end_deg'")) << msg;
  EXPECT_TRUE(Contains(msg, "after open_start_deg")) << msg;
}

TEST(RunSectionsTest, InlineTableProfile) {
  const ConfigNode root = ConfigNode::FromString(
      "profile:\n  kind: table\n  interpolation: linear\n"
      "  theta_deg: [0, 100, 150, 200, 250]\n  lift_mm: [0, 0, 10, 10, 0]\n",
      "t.yaml");
  const LiftProfile p = LoadProfileSection(root.Section("profile"));
  EXPECT_NEAR(p.LiftM(125.0), 0.005, 1e-15);
  EXPECT_DOUBLE_EQ(p.OpenStartDeg(), 100.0);
  EXPECT_DOUBLE_EQ(p.CloseEndDeg(), 250.0);
  root.Finish();
}

TEST(RunSectionsTest, TableProfileErrors) {
  std::string msg = ErrorOf([] {
    LoadProfileSection(
        ConfigNode::FromString("profile:\n  kind: table\n", "t.yaml").Section("profile"));
  });
  EXPECT_TRUE(Contains(msg, "t.yaml:2: key 'profile.kind'")) << msg;
  msg = ErrorOf([] {
    LoadProfileSection(ConfigNode::FromString("profile:\n  kind: table\n  theta_deg: [0, 10, 20]\n"
                                              "  lift_mm: [0, 1]\n",
                                              "t.yaml")
                           .Section("profile"));
  });
  EXPECT_TRUE(Contains(msg, "t.yaml:4: key 'profile.lift_mm'")) << msg;
  msg = ErrorOf([] {
    LoadProfileSection(ConfigNode::FromString("profile:\n  kind: table\n  theta_deg: [0, 20, 10]\n"
                                              "  lift_mm: [0, 1, 0]\n",
                                              "t.yaml")
                           .Section("profile"));
  });
  EXPECT_TRUE(Contains(msg, "t.yaml:3: key 'profile.theta_deg'")) << msg;
  EXPECT_TRUE(Contains(msg, "strictly increasing")) << msg;
  msg = ErrorOf([] {
    LoadProfileSection(
        ConfigNode::FromString("profile:\n  interpolation: spline\n", "t.yaml").Section("profile"));
  });
  EXPECT_TRUE(Contains(msg, "linear, monotone_cubic")) << msg;
}

TEST(RunSectionsTest, TableProfileFromCsvNextToTheYaml) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / "digihyd_run_sections_test";
  std::filesystem::create_directories(dir);
  {
    std::ofstream csv(dir / "lift.csv");
    csv << "# source = engine lift table\ntheta_deg,lift_mm\n";
    for (int k = 0; k < 360; ++k) {
      const double th = 2.0 * k;
      const double lift = (th > 120.0 && th < 360.0)
                              ? 17.0 * std::sin((th - 120.0) / 240.0 * 3.14159265358979)
                              : 0.0;
      csv << th << "," << lift << "\n";
    }
  }
  const std::string yaml_path = (dir / "run.yaml").string();
  {
    std::ofstream yaml(yaml_path);
    yaml << "profile:\n  kind: table\n  table_file: lift.csv\n";
  }
  const ConfigNode root = ConfigNode::LoadFile(yaml_path);
  const LiftProfile p = LoadProfileSection(root.Section("profile"));
  EXPECT_NEAR(p.MaxLiftM(), 0.017, 1e-9);
  EXPECT_NEAR(p.LiftM(240.0), 0.017, 1e-9);
  EXPECT_DOUBLE_EQ(p.OpenStartDeg(), 120.0);
  root.Finish();
  std::filesystem::remove_all(dir);
}

TEST(RunSectionsTest, LoadDefaultIsGeneratedWithTwoMegapascalAtEvo) {
  const ConfigNode root = ConfigNode::FromString("load: {}\n", "l.yaml");
  const CylinderPressureTable t = LoadLoadSection(root.Section("load"), EngineGeometry{}, 110.0);
  EXPECT_NEAR(t.DifferentialPa(110.0), 2.0e6, 1e-6);
  EXPECT_NEAR(t.PortPressurePa(), 0.3e6, 1e-9);
  EXPECT_NEAR(t.DifferentialPa(130.0), 2.0e6 * std::exp(-1.0), 300.0);
}

TEST(RunSectionsTest, LoadEvoDefaultsToTheProfileAndAcceptsUnits) {
  const ConfigNode root = ConfigNode::FromString("load:\n  dp_evo_mpa: 28 bar\n", "l.yaml");
  const CylinderPressureTable t = LoadLoadSection(root.Section("load"), EngineGeometry{}, 120.0);
  EXPECT_NEAR(t.DifferentialPa(120.0), 2.8e6, 1e-6);
}

TEST(RunSectionsTest, LoadKindsNoneConstantTable) {
  ConfigNode root =
      ConfigNode::FromString("load:\n  kind: none\n  port_pressure_mpa: 0.101325\n", "l.yaml");
  CylinderPressureTable t = LoadLoadSection(root.Section("load"), EngineGeometry{}, 110.0);
  EXPECT_DOUBLE_EQ(t.DifferentialPa(200.0), 0.0);
  root = ConfigNode::FromString(
      "load:\n  kind: constant\n  dp_mpa: -0.75\n  port_pressure_mpa: 0.9\n", "l.yaml");
  t = LoadLoadSection(root.Section("load"), EngineGeometry{}, 110.0);
  EXPECT_NEAR(t.DifferentialPa(13.0), -0.75e6, 1e-6);
  root = ConfigNode::FromString(
      "load:\n  kind: table\n  theta_deg: [0, 100, 200]\n  p_cyl_mpa: [1, 3, 1]\n", "l.yaml");
  t = LoadLoadSection(root.Section("load"), EngineGeometry{}, 110.0);
  EXPECT_NEAR(t.PressurePa(50.0), 2e6, 1e-6);
  root.Finish();
}

TEST(RunSectionsTest, LoadErrors) {
  std::string msg = ErrorOf([] {
    LoadLoadSection(ConfigNode::FromString("load:\n  dp_evo_mpa: -0.5\n", "l.yaml").Section("load"),
                    EngineGeometry{}, 110.0);
  });
  EXPECT_TRUE(Contains(msg, "l.yaml:2: key 'load.dp_evo_mpa'")) << msg;
  msg = ErrorOf([] {
    LoadLoadSection(ConfigNode::FromString("load:\n  evo_deg: 600\n", "l.yaml").Section("load"),
                    EngineGeometry{}, 110.0);
  });
  EXPECT_TRUE(Contains(msg, "l.yaml:2: key 'load.evo_deg'")) << msg;
  EXPECT_TRUE(Contains(msg, "compression_start_deg (540 deg)")) << msg;
  msg = ErrorOf([] {
    LoadLoadSection(
        ConfigNode::FromString("load:\n  combustion_duration_deg: 200\n", "l.yaml").Section("load"),
        EngineGeometry{}, 110.0);
  });
  EXPECT_TRUE(Contains(msg, "l.yaml:1: key 'load'")) << msg;  // a conflict of several keys
  msg = ErrorOf([] {
    LoadLoadSection(ConfigNode::FromString("load:\n  kind: table\n  theta_deg: [0, 10]\n"
                                           "  p_cyl_mpa: [1]\n",
                                           "l.yaml")
                        .Section("load"),
                    EngineGeometry{}, 110.0);
  });
  EXPECT_TRUE(Contains(msg, "l.yaml:4: key 'load.p_cyl_mpa'")) << msg;
  msg = ErrorOf([] {
    LoadLoadSection(ConfigNode::FromString("load:\n  kind: blowdown\n", "l.yaml").Section("load"),
                    EngineGeometry{}, 110.0);
  });
  EXPECT_TRUE(Contains(msg, "generated, table, constant, none")) << msg;
}

TEST(RunSectionsTest, EveryKeyIsReadWhateverTheKindSoFinishOnlyFlagsTypos) {
  const ConfigNode root = ConfigNode::FromString(
      "load:\n  kind: none\n  dp_evo_mpa: 2.0\n  decay_constant_deg: 20\n  dp_mpa: 0\n"
      "profile:\n  kind: polynomial\n  interpolation: linear\n"
      "engine:\n  rpm: 900\n  strok_m: 0.28\n",
      "k.yaml");
  LoadLoadSection(root.Section("load"), EngineGeometry{}, 110.0);
  LoadProfileSection(root.Section("profile"));
  LoadEngineSection(root.Section("engine"));
  const std::string msg = ErrorOf([&] { root.Finish(); });
  EXPECT_TRUE(Contains(msg,
                       "k.yaml:11: unknown key 'engine.strok_m' (expected one of: rpm, "
                       "bore_m, stroke_m"))
      << msg;
}

}  // namespace
}  // namespace digihyd
