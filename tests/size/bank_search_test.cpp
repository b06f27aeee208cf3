// The search: bank shapes, the box, the exhaustive grid within the budget, and on a tiny study
// (2 points, 3 cycles, a 4-value catalogue) the optimizer agrees with the exhaustive search on
// the best catalogue candidate.

#include "size/bank_search.h"

#include <cstdlib>
#include <filesystem>

#include <gtest/gtest.h>

#include "core/config.h"
#include "sim/run_config.h"

namespace digihyd {
namespace {

std::string SourceDir() {
  const char* s = std::getenv("DIGIHYD_SOURCE_DIR");
  return s ? s : ".";
}

TEST(BankSearchTest, ShapesAndCodings) {
  const BankShape s = ParseBankShape("2+4", "fibonacci");
  EXPECT_EQ(s.supply_valves, 2);
  EXPECT_EQ(s.tank_valves, 4);
  EXPECT_EQ(s.scheme, CodingScheme::kFibonacci);
  EXPECT_TRUE(ParseBankShape("3+3", "free").free);
  for (const char* bad : {"3", "3+", "0+3", "9+1", "3+3x", "a+b"}) {
    EXPECT_THROW(ParseBankShape(bad, "binary"), InputError) << bad;
  }
  EXPECT_THROW(ParseBankShape("3+3", "gray"), InputError);
}

TEST(BankSearchTest, BoxHoldsTheShippedBanksAndExhaustiveKeepsTheBudget) {
  const RatingCatalogue r20 = DefaultCatalogue();
  const BankShape shape = ParseBankShape("3+3", "binary");
  const SearchBox box = MakeSearchBox(shape, r20);
  auto has = [](const std::vector<double>& v, double q) {
    return std::find(v.begin(), v.end(), q) != v.end();
  };
  EXPECT_TRUE(has(box.supply_grid, 2.5));
  EXPECT_TRUE(has(box.tank_grid, 4.5));
  for (int budget : {1, 4, 12, 30}) {
    const auto c = ExhaustiveCandidates(shape, box, r20, budget);
    EXPECT_LE(static_cast<int>(c.size()), budget);
    EXPECT_GE(static_cast<int>(c.size()), 1);
    for (const BankCandidate& b : c) {
      EXPECT_EQ(b.supply_lpm.size(), 3u);
      EXPECT_EQ(RoundCandidate(r20, b), b);  // catalogue values
    }
  }
  const BankShape free = ParseBankShape("2+2", "free");
  const auto f = ExhaustiveCandidates(free, MakeSearchBox(free, r20), r20, 20);
  EXPECT_LE(f.size(), 20u);
  EXPECT_GE(f.size(), 10u);
  EXPECT_THROW(MakeSearchBox(shape, RatingCatalogue{"tiny", {0.1}}), InputError);
}

class TinyStudy {
 public:
  explicit TinyStudy(const std::string& name) {
    dir_ = std::filesystem::temp_directory_path() / ("digihyd-bank-search-" + name);
    std::filesystem::remove_all(dir_);
    settings_.base = std::make_shared<const ConfigSource>(
        ConfigSource::FromFile(SourceDir() + "/configs/w20-exhaust-3p3.yaml"));
    settings_.base_banks = ParseRunConfig(settings_.base->yaml_text, settings_.base->name).banks;
    settings_.grid.name = "tiny";
    settings_.grid.points = {OperatingPoint{17, 900, 2.0, 25}, OperatingPoint{12.5, 900, 0, 25}};
    settings_.grid.origins = {"tiny #1", "tiny #2"};
    settings_.faults = FaultSet::kNone;
    settings_.cycles = 3;
    settings_.settled_cycles = 2;
    options_.threads = 2;
    options_.results_dir = (dir_ / "results").string();
    options_.header = {{"command", "size-test"}};
    options_.progress.enabled = false;
  }
  ~TinyStudy() { std::filesystem::remove_all(dir_); }
  SizingEvaluator Evaluator() const { return SizingEvaluator(settings_, options_); }

 private:
  std::filesystem::path dir_;
  SizingSettings settings_;
  StudyOptions options_;
};

TEST(BankSearchTest, OptimizerAgreesWithExhaustiveOnATinyStudy) {
  const RatingCatalogue cat{"tiny", {5, 8, 12.5, 20}};
  const BankShape shape = ParseBankShape("2+2", "equal");
  const SearchBox box = MakeSearchBox(shape, cat);
  ASSERT_EQ(box.supply_grid.size() * box.tank_grid.size(), 12u);

  TinyStudy a("exhaustive");
  SizingEvaluator ea = a.Evaluator();
  const SearchResult ex = RunExhaustiveSearch(shape, box, cat, 16, &ea);
  ASSERT_FALSE(ex.interrupted);
  EXPECT_EQ(ex.evaluated, 12);  // the whole 4 x 3 catalogue grid
  ASSERT_GE(ex.best, 0);

  TinyStudy b("optimizer");
  SizingEvaluator eb = b.Evaluator();
  const SearchResult opt = RunOptimizerSearch(shape, box, cat, 12, &eb);
  ASSERT_FALSE(opt.interrupted);
  EXPECT_LE(opt.evaluated, 12);
  ASSERT_GE(opt.best, 0);
  EXPECT_EQ(opt.ranking[static_cast<std::size_t>(opt.best)].id,
            ex.ranking[static_cast<std::size_t>(ex.best)].id);
  EXPECT_EQ(opt.ranking[static_cast<std::size_t>(opt.best)].worst_case_error_m,
            ex.ranking[static_cast<std::size_t>(ex.best)].worst_case_error_m);
}

}  // namespace
}  // namespace digihyd
