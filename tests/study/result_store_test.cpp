#include "study/result_store.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "core/config.h"
#include "tests/core/error_message.h"

namespace digihyd {
namespace {

using test_support::Contains;
using test_support::ErrorOf;

class ResultStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (std::filesystem::temp_directory_path() /
            ("digihyd-store-" +
             std::string(::testing::UnitTest::GetInstance()->current_test_info()->name())))
               .string();
    std::filesystem::remove_all(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  static nlohmann::json Record(const std::string& id, double value) {
    return {{"id", id}, {"status", "ok"}, {"result", {{"v", value}}}};
  }
  std::string Slurp(const std::string& name) const {
    std::ifstream f(dir_ + "/" + name, std::ios::binary);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }
  void AppendRaw(const std::string& name, const std::string& text) const {
    std::ofstream(dir_ + "/" + name, std::ios::app | std::ios::binary) << text;
  }

  std::string dir_;
  const nlohmann::json header_ = {{"command", "test"}, {"cycles", 3}};
};

TEST_F(ResultStoreTest, AppendsLinesAndReadsThemBack) {
  ResultStore store(dir_, header_);
  EXPECT_FALSE(store.HasParts());
  store.OpenPart(0, 1);
  store.Append(Record("a", 1.5));
  store.Append({{"id", "b"}, {"status", "failed"}, {"error", "diverged at 0.1 s"}});
  EXPECT_TRUE(store.HasParts());
  EXPECT_EQ(store.part_path(), dir_ + "/results.jsonl");
  // Header and two records, each a whole line, on disk right away.
  const std::string text = Slurp("results.jsonl");
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 3);
  const auto all = ResultStore(dir_, header_).ReadAll();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_TRUE(all.at("a").ok);
  EXPECT_DOUBLE_EQ(all.at("a").result.at("v").get<double>(), 1.5);
  EXPECT_FALSE(all.at("b").ok);
  EXPECT_EQ(all.at("b").error, "diverged at 0.1 s");
}

TEST_F(ResultStoreTest, TruncatedLastLineIsIgnoredAndCutBeforeAppending) {
  {
    ResultStore store(dir_, header_);
    store.OpenPart(0, 1);
    store.Append(Record("a", 1.0));
  }
  AppendRaw("results.jsonl", "{\"id\": \"b\", \"status\": \"o");  // a write cut by a kill
  EXPECT_EQ(ResultStore(dir_, header_).ReadAll().size(), 1u);
  ResultStore store(dir_, header_);
  store.OpenPart(0, 1);
  store.Append(Record("b", 2.0));
  const auto all = ResultStore(dir_, header_).ReadAll();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_DOUBLE_EQ(all.at("b").result.at("v").get<double>(), 2.0);
  EXPECT_EQ(Slurp("results.jsonl").find("\"o{"), std::string::npos);
}

TEST_F(ResultStoreTest, TruncatedHeaderStartsThePartAgain) {
  std::filesystem::create_directories(dir_);
  AppendRaw("results.jsonl", "{\"format\": \"digihyd-st");
  EXPECT_TRUE(ResultStore(dir_, header_).ReadAll().empty());
  ResultStore store(dir_, header_);
  store.OpenPart(0, 1);
  store.Append(Record("a", 1.0));
  EXPECT_EQ(ResultStore(dir_, header_).ReadAll().size(), 1u);
}

TEST_F(ResultStoreTest, MalformedCompleteLineNamesFileAndLine) {
  {
    ResultStore store(dir_, header_);
    store.OpenPart(0, 1);
    store.Append(Record("a", 1.0));
  }
  AppendRaw("results.jsonl", "not json\n");
  const std::string msg = ErrorOf([&] { ResultStore(dir_, header_).ReadAll(); });
  EXPECT_TRUE(Contains(msg, "results.jsonl:3: malformed study result")) << msg;
  std::filesystem::remove_all(dir_);
  {
    ResultStore store(dir_, header_);
    store.OpenPart(0, 1);
  }
  AppendRaw("results.jsonl", "{\"id\": 3}\n");
  const std::string no_status = ErrorOf([&] { ResultStore(dir_, header_).ReadAll(); });
  EXPECT_TRUE(Contains(no_status, "results.jsonl:2")) << no_status;
}

TEST_F(ResultStoreTest, ResultsOfAnotherStudyAreRefused) {
  {
    ResultStore store(dir_, header_);
    store.OpenPart(0, 1);
  }
  const nlohmann::json other = {{"command", "test"}, {"cycles", 20}};
  const std::string msg = ErrorOf([&] { ResultStore(dir_, other).ReadAll(); });
  EXPECT_TRUE(Contains(msg, "results of a different study")) << msg;
  EXPECT_TRUE(Contains(msg, "'cycles' (3 there, 20 now)")) << msg;
  std::filesystem::remove_all(dir_);
  std::filesystem::create_directories(dir_);
  AppendRaw("results.jsonl", "{\"something\": 1}\n");
  EXPECT_TRUE(Contains(ErrorOf([&] { ResultStore(dir_, header_).ReadAll(); }),
                       "not a digihyd study results file"));
}

TEST_F(ResultStoreTest, RankPartsAreMergedOnRead) {
  EXPECT_EQ(ResultStore::PartName(0, 1), "results.jsonl");
  EXPECT_EQ(ResultStore::PartName(2, 3), "results.rank2.jsonl");
  for (int rank = 0; rank < 3; ++rank) {
    ResultStore store(dir_, header_);
    store.OpenPart(rank, 3);
    store.Append(Record("job" + std::to_string(rank), rank));
  }
  {
    ResultStore single(dir_, header_);  // an earlier run as one process
    single.OpenPart(0, 1);
    single.Append(Record("job9", 9));
    single.Append(Record("job1", 100));  // the same id again: the first record read wins
  }
  std::ofstream(dir_ + "/notes.txt") << "not a part\n";
  const auto all = ResultStore(dir_, header_).ReadAll();
  ASSERT_EQ(all.size(), 4u);
  EXPECT_DOUBLE_EQ(all.at("job2").result.at("v").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(all.at("job9").result.at("v").get<double>(), 9.0);
  EXPECT_EQ(all.count("job1"), 1u);
}

TEST_F(ResultStoreTest, ParseRecordNeedsIdAndStatus) {
  JobRecord r;
  EXPECT_TRUE(ResultStore::ParseRecord(Record("x", 1), &r));
  EXPECT_FALSE(ResultStore::ParseRecord({{"id", "x"}}, &r));
  EXPECT_FALSE(ResultStore::ParseRecord({{"id", "x"}, {"status", "maybe"}}, &r));
  EXPECT_FALSE(ResultStore::ParseRecord(nlohmann::json::array(), &r));
}

}  // namespace
}  // namespace digihyd
