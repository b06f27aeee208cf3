#include "study/rank_group.h"

#include <algorithm>
#include <cstdlib>
#include <numeric>
#include <set>

#include <gtest/gtest.h>

namespace digihyd {
namespace {

TEST(RankGroupTest, PartitionGivesEveryJobToExactlyOneRank) {
  std::vector<double> costs;
  for (int i = 0; i < 81; ++i) costs.push_back(1.0 + (i / 9) % 3);  // three cost classes
  for (int size : {1, 2, 3, 7, 100}) {
    SCOPED_TRACE(size);
    std::multiset<std::size_t> all;
    double most = 0.0, least = 1e300;
    for (int rank = 0; rank < size; ++rank) {
      const std::vector<std::size_t> mine = PartitionJobs(costs, rank, size);
      all.insert(mine.begin(), mine.end());
      double cost = 0.0;
      for (std::size_t i = 0; i < mine.size(); ++i) {
        cost += costs[mine[i]];
        // Each rank runs its share longest first.
        if (i > 0) {
          EXPECT_GE(costs[mine[i - 1]], costs[mine[i]]);
        }
      }
      most = std::max(most, cost);
      least = std::min(least, cost);
    }
    EXPECT_EQ(all.size(), costs.size());
    for (std::size_t i = 0; i < costs.size(); ++i) EXPECT_EQ(all.count(i), 1u);
    // Dealing by decreasing cost keeps the shares within one long job of each other.
    if (size < 81) {
      EXPECT_LE(most - least, 3.0 + 1e-12);
    }
  }
}

TEST(RankGroupTest, EqualCostsKeepListOrder) {
  const std::vector<std::size_t> mine = PartitionJobs(std::vector<double>(7, 1.0), 1, 3);
  EXPECT_EQ(mine, (std::vector<std::size_t>{1, 4}));
  EXPECT_TRUE(PartitionJobs(std::vector<double>(3, 1.0), 3, 3).empty());  // no such rank
}

TEST(RankGroupTest, WithoutMpirunThisProcessIsAlone) {
  if (StartedByMpirun()) GTEST_SKIP() << "running under mpirun";
  const auto group = JoinLaunchRanks();
  EXPECT_EQ(group->rank(), 0);
  EXPECT_EQ(group->size(), 1);
  group->Barrier();
  EXPECT_TRUE(group->AnyOf(true));
  EXPECT_FALSE(group->AnyOf(false));
}

}  // namespace
}  // namespace digihyd
