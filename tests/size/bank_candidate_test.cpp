// Candidates: the P=..;T=.. syntax, their overrides read by the strict loader, flow states per
// edge, and the catalogue.

#include "size/bank_candidate.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "core/config.h"
#include "sim/run_config.h"
#include "study/study_job.h"

namespace digihyd {
namespace {

std::string SourceDir() {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return s ? s : ".";
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(BankCandidateTest, IdRoundTripsAndSortsEachEdge) {
  const BankCandidate c = ParseCandidate(" T=18, 4.5 ,9 ; P=2.5,5,10");
  EXPECT_EQ(c.supply_lpm, (std::vector<double>{2.5, 5, 10}));
  EXPECT_EQ(c.tank_lpm, (std::vector<double>{4.5, 9, 18}));
  EXPECT_EQ(CandidateId(c), "P=2.5,5,10;T=4.5,9,18");
  EXPECT_EQ(ParseCandidate(CandidateId(c)), c);
}

TEST(BankCandidateTest, MalformedBanksAreNamed) {
  EXPECT_NE(ErrorOf([] { ParseCandidate("P=2.5,5"); }).find("both edges"), std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseCandidate("P=2.5,x;T=1"); }).find("'x' is not a positive"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseCandidate("P=2.5;T=-1"); }).find("'-1'"), std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseCandidate("P=1;P=2;T=1"); }).find("given twice"), std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseCandidate("Q=1;T=1"); }).find("not an edge"), std::string::npos);
  EXPECT_NE(ErrorOf([] { ParseCandidate("P=1,1,1,1,1,1,1,1,1;T=1"); }).find("1..8"),
            std::string::npos);
}

TEST(BankCandidateTest, OverridesInstallTheRatingsAndKeepTheBaseTiming) {
  // The shipped 3+3 sets count and first_rating_lpm; the sections are replaced whole.
  const ConfigSource base = ConfigSource::FromFile(SourceDir() + "/configs/w20-exhaust-3p3.yaml");
  std::string text = base.yaml_text;
  // A slower valve in the base must stay slower in the candidate.
  const std::string key = "delay_on_ms: 0.5";
  text.replace(text.find(key), key.size(), "delay_on_ms: 0.7");
  const RunConfig b = ParseRunConfig(text, base.name);
  const BankCandidate c{{2, 4}, {3, 6, 12, 24}};
  const RunConfig r = ParseRunConfig(text, base.name, CandidateOverrides(c, b.banks));
  ASSERT_EQ(r.banks.supply_bank.valves.size(), 2u);
  ASSERT_EQ(r.banks.tank_bank.valves.size(), 4u);
  EXPECT_NEAR(units::ToLpm(r.banks.supply_bank.valves[1].rating_m3s), 4.0, 1e-12);
  EXPECT_NEAR(units::ToLpm(r.banks.tank_bank.valves[3].rating_m3s), 24.0, 1e-12);
  EXPECT_NEAR(r.banks.supply_bank.valves[0].delay_on_s, 0.7e-3, 1e-15);
  EXPECT_NEAR(r.banks.tank_bank.valves[0].delay_on_s, 0.5e-3, 1e-15);
  EXPECT_NEAR(r.banks.supply_bank.valves[0].rating_dp_pa, 0.5e6, 1e-6);
}

TEST(BankCandidateTest, FlowStatesOfBinaryAndEqualEdges) {
  const EdgeFlowStates binary = FlowStatesOfEdge({2.5, 5, 10});
  EXPECT_EQ(binary.distinct_states, 8);
  EXPECT_NEAR(binary.resolution, 1.0 / 7.0, 1e-12);
  EXPECT_NEAR(binary.smallest_step_lpm, 2.5, 1e-12);
  EXPECT_NEAR(binary.installed_lpm, 17.5, 1e-12);
  const EdgeFlowStates equal = FlowStatesOfEdge({4, 4, 4});  // PNM: duplicates merge
  EXPECT_EQ(equal.distinct_states, 4);
  EXPECT_NEAR(equal.resolution, 1.0 / 3.0, 1e-12);
  EXPECT_EQ(CodedRatingsLpm(CodingScheme::kFibonacci, 4, 1.5),
            (std::vector<double>{1.5, 3, 4.5, 7.5}));
}

TEST(BankCandidateTest, CatalogueRoundsOnALogScale) {
  const RatingCatalogue r20 = DefaultCatalogue();
  EXPECT_EQ(RoundToCatalogue(r20, 2.5), 2.5);
  EXPECT_EQ(RoundToCatalogue(r20, 4.7), 4.5);  // log-nearer 4.5 than 5
  EXPECT_EQ(RoundToCatalogue(r20, 0.2), 1.0);  // below the range: the smallest
  EXPECT_EQ(RoundToCatalogue(r20, 99.0), 40.0);
  EXPECT_EQ(RoundCandidate(r20, {{9.6, 2.4, 4.9}, {17.9}}), (BankCandidate{{2.5, 5, 10}, {18}}));
  // Every binary bank on an R20 entry rounds onto R20 entries (the series doubles every 6).
  for (double q : r20.ratings_lpm) {
    if (q > 10) break;
    const BankCandidate c{CodedRatingsLpm(CodingScheme::kBinary, 3, q), {q}};
    const BankCandidate rc = RoundCandidate(r20, c);
    for (std::size_t i = 0; i < 3; ++i)
      EXPECT_NEAR(rc.supply_lpm[i], c.supply_lpm[i], 0.03 * c.supply_lpm[i]);
  }
}

TEST(BankCandidateTest, CatalogueFileErrorsNameTheLine) {
  const auto dir = std::filesystem::temp_directory_path() / "digihyd-catalogue-test";
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name) << text;
    return (dir / name).string();
  };
  const RatingCatalogue c =
      ReadCatalogueFile(write("ok.txt", "# ratings\n5\n2.5  # small\n\n10\n"));
  EXPECT_EQ(c.ratings_lpm, (std::vector<double>{2.5, 5, 10}));
  EXPECT_NE(ErrorOf([&] { ReadCatalogueFile(write("bad.txt", "2.5\nabc\n")); }).find("bad.txt:2"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadCatalogueFile(write("dup.txt", "2.5\n2.5\n")); }).find("twice"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadCatalogueFile(write("empty.txt", "# none\n")); }).find("no ratings"),
            std::string::npos);
  EXPECT_NE(ErrorOf([&] { ReadCatalogueFile((dir / "missing.txt").string()); }).find("cannot read"),
            std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace digihyd
