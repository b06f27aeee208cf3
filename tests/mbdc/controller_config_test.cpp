#include "mbdc/controller_config.h"

#include <string>

#include <gtest/gtest.h>

#include "mbdc/computation_delay.h"
#include "valvebank/bank_config.h"

namespace digihyd {
namespace {

ControllerConfig Load(const std::string& yaml, bool finish = true) {
  const ConfigNode root = ConfigNode::FromString(yaml, "test.yaml");
  ControllerConfig c = LoadControllerConfig(root);
  if (finish) root.Finish();
  return c;
}

std::string ErrorOf(const std::string& yaml) {
  try {
    Load(yaml);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ControllerConfigTest, DefaultsWhenTheSectionIsAbsent) {
  const ControllerConfig c = Load("plant: {}\n", false);
  EXPECT_EQ(c.kind, ControllerKind::kP);
  EXPECT_DOUBLE_EQ(c.period_s, 0.2e-3);
  EXPECT_FALSE(c.computation_delay);
  EXPECT_DOUBLE_EQ(c.p.kp_open_per_m, 50.0);
  EXPECT_FALSE(c.kp_open_given);
  EXPECT_DOUBLE_EQ(c.advance.lift_fraction, 0.5);
  EXPECT_TRUE(c.advance.adapt);
  EXPECT_EQ(c.mbc.states, 101);
  EXPECT_EQ(c.mbc.gain_rows.size(), 6u);
  EXPECT_EQ(c.mbdc.search, MbdcSearch::kExhaustive);
  EXPECT_DOUBLE_EQ(c.mbdc.weights.pressure, 0.0);
  EXPECT_LT(c.mbdc.request_lead_s, 0.0);                           // automatic
  EXPECT_DOUBLE_EQ(c.mbdc.pressure_damping.gain_m_s_per_pa, 0.0);  // pressure damping off
  EXPECT_DOUBLE_EQ(c.mbdc.landing_lift_m, 0.0);                    // landing off
  EXPECT_DOUBLE_EQ(c.mbc.start_boost_lift_m, 0.0);                 // boost off by default
  EXPECT_GT(c.mbdc.weights.cross_flow, 100.0 * c.mbdc.weights.switching);
}

TEST(ControllerConfigTest, ReadsEveryKeyInItsUnit) {
  const ControllerConfig c = Load(R"(
controller:
  kind: mbdc
  period_ms: 0.25
  computation_delay: true
  advance: {open_ms: 1.2, close_ms: 0.8, adapt: false, gain: 0.3, deadband_ms: 0.1,
            lift_fraction: 0.4, max_ms: 4, tolerance_ms: 0.05}
  p: {kp_open_per_m: 72.5, close_factor: 1.2}
  mbc:
    states: 51
    start_boost_lift_mm: 0.5
    table:
      - [0.017, 900, 120, 90, 0.9, 1.1, 1.0]
      - [0.010, 900, 110, 80, 0.8, 1.0, 0.5]
  mbdc:
    search: neighbourhood
    hamming_distance: 3
    weights: {velocity: 2, cross_flow: 500, switching: 0.1, pressure: 0.5}
    velocity_scale_m_s: 0.2
    pressure_scale_mpa: 2
    pressure_ref_mpa: 7
    chamber_volume_l: 0.05
    bulk_modulus_mpa: 1000
    min_on_ms: 1.5
    min_off_ms: 1
    prediction_lead_ms: 0.6
    request_lead_ms: 0.4
    pressure_damping_m_s_per_mpa: 0.05
    pressure_damping_time_ms: 2
    landing_lift_mm: 0.8
    landing_full_rpm: 450
    landing_off_rpm: 800
)");
  EXPECT_EQ(c.kind, ControllerKind::kMbdc);
  EXPECT_DOUBLE_EQ(c.period_s, 0.25e-3);
  EXPECT_TRUE(c.computation_delay);
  EXPECT_DOUBLE_EQ(c.advance.open_s, 1.2e-3);
  EXPECT_DOUBLE_EQ(c.advance.close_s, 0.8e-3);
  EXPECT_FALSE(c.advance.adapt);
  EXPECT_DOUBLE_EQ(c.advance.gain, 0.3);
  EXPECT_DOUBLE_EQ(c.advance.deadband_s, 0.1e-3);
  EXPECT_DOUBLE_EQ(c.advance.lift_fraction, 0.4);
  EXPECT_DOUBLE_EQ(c.advance.max_s, 4e-3);
  EXPECT_DOUBLE_EQ(c.advance.tolerance_s, 0.05e-3);
  EXPECT_TRUE(c.kp_open_given);
  EXPECT_DOUBLE_EQ(c.p.kp_open_per_m, 72.5);
  EXPECT_DOUBLE_EQ(c.p.close_factor, 1.2);
  EXPECT_EQ(c.mbc.states, 51);
  EXPECT_DOUBLE_EQ(c.mbc.start_boost_lift_m, 0.5e-3);
  ASSERT_EQ(c.mbc.gain_rows.size(), 2u);
  EXPECT_DOUBLE_EQ(c.mbc.gain_rows[1].gains.kp_close_per_s, 80.0);
  EXPECT_DOUBLE_EQ(c.mbc.gain_rows[1].gains.start_velocity_m_s, 0.5);
  EXPECT_EQ(c.mbdc.search, MbdcSearch::kNeighbourhood);
  EXPECT_EQ(c.mbdc.hamming_distance, 3);
  EXPECT_DOUBLE_EQ(c.mbdc.weights.velocity, 2.0);
  EXPECT_DOUBLE_EQ(c.mbdc.weights.cross_flow, 500.0);
  EXPECT_DOUBLE_EQ(c.mbdc.weights.switching, 0.1);
  EXPECT_DOUBLE_EQ(c.mbdc.weights.pressure, 0.5);
  EXPECT_DOUBLE_EQ(c.mbdc.velocity_scale_m_s, 0.2);
  EXPECT_DOUBLE_EQ(c.mbdc.pressure_scale_pa, 2e6);
  EXPECT_DOUBLE_EQ(c.mbdc.pressure_ref_pa, 7e6);
  EXPECT_NEAR(c.mbdc.chamber_capacitance_m3_per_pa, 5e-5 / 1e9, 1e-20);
  EXPECT_DOUBLE_EQ(c.mbdc.min_on_s, 1.5e-3);
  EXPECT_DOUBLE_EQ(c.mbdc.min_off_s, 1e-3);
  EXPECT_DOUBLE_EQ(c.mbdc.prediction_lead_s, 0.6e-3);
  EXPECT_DOUBLE_EQ(c.mbdc.request_lead_s, 0.4e-3);
  EXPECT_DOUBLE_EQ(c.mbdc.pressure_damping.gain_m_s_per_pa, 0.05e-6);
  EXPECT_DOUBLE_EQ(c.mbdc.pressure_damping.time_constant_s, 2e-3);
  EXPECT_DOUBLE_EQ(c.mbdc.landing_lift_m, 0.8e-3);
  EXPECT_DOUBLE_EQ(c.mbdc.landing_full_rpm, 450.0);
  EXPECT_DOUBLE_EQ(c.mbdc.landing_off_rpm, 800.0);
  // MBDC shares the MBC gain table and start boost.
  EXPECT_EQ(c.mbdc.gain_rows.size(), 2u);
  EXPECT_DOUBLE_EQ(c.mbdc.start_boost_lift_m, 0.5e-3);
}

TEST(ControllerConfigTest, StringValuesWithUnitsConvert) {
  const ControllerConfig c = Load("controller:\n  period_ms: \"200 us\"\n");
  EXPECT_NEAR(c.period_s, 0.2e-3, 1e-12);
}

TEST(ControllerConfigTest, BadInputNamesTheKey) {
  EXPECT_NE(ErrorOf("controller:\n  kind: pid\n").find("controller.kind"), std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  mbdc:\n    search: greedy\n").find("controller.mbdc.search"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  mbdc:\n    weights: {switching: -1}\n")
                .find("controller.mbdc.weights.switching"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  p: {kp_open_per_m: 0}\n").find("kp_open_per_m"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  period_ms: -1\n").find("period_ms"), std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  advance: {gain: 2}\n").find("controller.advance.gain"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  advance: {open_ms: 9, max_ms: 5}\n").find("open_ms"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  mbc: {states: 2}\n").find("controller.mbc.states"),
            std::string::npos);
  // Incomplete lift x rpm grid.
  EXPECT_NE(ErrorOf("controller:\n  mbc:\n    table: [[0.017, 820, 1, 1, 1, 1, 1], "
                    "[0.0085, 400, 1, 1, 1, 1, 1]]\n")
                .find("controller.mbc.table"),
            std::string::npos);
  // Sorted search ignores switching: it must be set to 0 explicitly.
  EXPECT_NE(ErrorOf("controller:\n  mbdc: {search: sorted}\n").find("controller.mbdc.search"),
            std::string::npos);
  EXPECT_EQ(ErrorOf("controller:\n  mbdc: {search: sorted, weights: {switching: 0}}\n"), "");
  EXPECT_NE(ErrorOf("controller:\n  mbdc: {weights: {velocity: 0, cross_flow: 0, switching: 0}}\n")
                .find("weights"),
            std::string::npos);
  // Unknown key (misspelt) is reported by Finish with its path.
  EXPECT_NE(ErrorOf("controller:\n  p: {kp_open: 40}\n").find("controller.p.kp_open"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  mbdc: {hamming: 2}\n").find("controller.mbdc.hamming"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  mbdc: {landing_lift_mm: 9}\n")
                .find("controller.mbdc.landing_lift_mm"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller:\n  mbdc: {landing_full_rpm: 800, landing_off_rpm: 400}\n")
                .find("controller.mbdc.landing_off_rpm"),
            std::string::npos);
}

TEST(ControllerConfigTest, FactoryBuildsEachKind) {
  ControllerConfig cfg;
  ControllerContext ctx;
  cfg.kind = ControllerKind::kP;
  EXPECT_EQ(MakeController(cfg, ctx)->Name(), "p");
  cfg.kind = ControllerKind::kMbc;
  EXPECT_EQ(MakeController(cfg, ctx)->Name(), "mbc");
  cfg.kind = ControllerKind::kMbdc;
  EXPECT_THROW(MakeController(cfg, ctx), InputError);  // no banks
  const ValveBanksConfig banks = DefaultValveBanksConfig();
  const ValveBank supply(banks.supply_bank), tank(banks.tank_bank);
  ctx.supply_bank = &supply;
  ctx.tank_bank = &tank;
  EXPECT_EQ(MakeController(cfg, ctx)->Name(), "mbdc");
  cfg.p.kp_open_per_m = -1.0;
  cfg.kind = ControllerKind::kP;
  EXPECT_THROW(MakeController(cfg, ctx), InputError);
}

TEST(ControllerConfigTest, ComputationDelayHoldsTheCommandOnePeriod) {
  ControllerConfig cfg;
  cfg.kind = ControllerKind::kP;
  cfg.p.kp_open_per_m = 100.0;
  cfg.computation_delay = true;
  auto c = MakeController(cfg, ControllerContext{});
  EXPECT_NE(dynamic_cast<ComputationDelayController*>(c.get()), nullptr);
  Measurements m;
  ReferenceSample r;
  r.phase = ProfilePhase::kOpening;
  ValveCommand out;
  r.position_m = 0.001;
  c->Step(m, r, &out);
  EXPECT_EQ(out.spool_demand, 0.0);  // nothing computed before
  r.position_m = 0.002;
  c->Step(m, r, &out);
  EXPECT_NEAR(out.spool_demand, 0.1, 1e-12);  // the previous step's command
}

TEST(ControllerConfigTest, StateKindAndIlcLayer) {
  const ControllerConfig c = Load(
      "controller:\n  kind: state\n  state: {kp_close_per_m: 150, sections_mm: [3, 14],\n"
      "    ref_kv_s_per_m: [0.1, 0.2, 0.3]}\n  ilc: {gain: 0.2, lead_points: 3, segments: true,\n"
      "    tolerance_mm: 0.1, repeatable_only: true}\n");
  EXPECT_EQ(c.kind, ControllerKind::kState);
  EXPECT_DOUBLE_EQ(c.state.kp_close_per_m, 150.0);
  EXPECT_DOUBLE_EQ(c.state.section_upper_m[0], 3e-3);
  EXPECT_DOUBLE_EQ(c.state.ref_kv_s_per_m[2], 0.3);
  EXPECT_TRUE(c.ilc_enabled);
  EXPECT_DOUBLE_EQ(c.ilc.gain, 0.2);
  EXPECT_EQ(c.ilc.lead_points, 3);
  EXPECT_TRUE(c.ilc.segments);
  EXPECT_DOUBLE_EQ(c.ilc.tolerance_m, 0.1e-3);
  EXPECT_TRUE(c.ilc.repeatable_only);
  // The factory puts the ILC outermost, over the closed-phase wrapper.
  auto made = MakeController(c, ControllerContext{});
  EXPECT_NE(dynamic_cast<IlcController*>(made.get()), nullptr);
  EXPECT_EQ(made->Name(), "state");
  EXPECT_FALSE(Load("controller: {ilc: {enabled: false}}\n").ilc_enabled);
  EXPECT_FALSE(Load("controller: {kind: p}\n").ilc_enabled);
  EXPECT_NE(ErrorOf("controller: {ilc: {grid_deg: 7}}\n").find("grid_deg"), std::string::npos);
  EXPECT_NE(ErrorOf("controller: {state: {sections_mm: [5, 4]}}\n").find("sections_mm"),
            std::string::npos);
  EXPECT_NE(ErrorOf("controller: {ilc: {gainn: 1}}\n").find("gainn"), std::string::npos);
}

}  // namespace
}  // namespace digihyd

namespace digihyd {
namespace {

TEST(ControllerConfigTest, ScheduleServesMbcAndMbdc) {
  const ControllerConfig c = Load(
      "controller:\n  kind: mbdc\n  schedule:\n"
      "    - [17, 900, 0, 650, 300, 0.9, 0.85, 0.6]\n"
      "    - [17, 900, 2.8, 700, 300, 0.9, 0.85, 0.6]\n");
  ASSERT_EQ(c.mbc.gain_rows.size(), 2u);
  EXPECT_DOUBLE_EQ(c.mbdc.gain_rows[1].dp_evo_pa, 2.8e6);
  EXPECT_DOUBLE_EQ(c.mbdc.gain_rows[1].gains.kp_open_per_s, 700);
}

TEST(ControllerConfigTest, ScheduleAndMbcTableExcludeEachOther) {
  const std::string e = ErrorOf(
      "controller:\n  schedule:\n    - [17, 900, 0, 650, 300, 0.9, 0.85, 0.6]\n"
      "  mbc:\n    table:\n      - [0.017, 900, 650, 300, 0.9, 0.85, 0.6]\n");
  EXPECT_NE(e.find("controller.mbc.table"), std::string::npos) << e;
  EXPECT_NE(e.find("replaces it"), std::string::npos) << e;
}

}  // namespace
}  // namespace digihyd
