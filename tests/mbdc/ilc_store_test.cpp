#include "mbdc/ilc_store.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/config.h"

namespace digihyd {
namespace {

std::string TempPath(const std::string& name) {
  return (std::filesystem::temp_directory_path() / ("digihyd_ilc_store_" + name)).string();
}

TEST(IlcStoreTest, SaveLoadRoundTrip) {
  IlcStore s(2.0);
  std::vector<double> a(360, 0.0), b(360, 0.0);
  a[100] = 0.4e-3;
  b[120] = -0.2e-3;
  s.Put(0.017, 900.0, a);
  s.Put(0.0085, 400.0, b);
  s.Put(0.017, 900.0, b);  // replaces
  const std::string path = TempPath("rt.csv");
  s.Save(path);
  IlcStore t(2.0);
  t.Load(path);
  ASSERT_EQ(t.entries().size(), 2u);
  EXPECT_NEAR(t.entries()[0].correction_m[120], -0.2e-3, 1e-12);
  EXPECT_NEAR(t.entries()[1].max_lift_m, 0.0085, 1e-12);
  std::filesystem::remove(path);
}

TEST(IlcStoreTest, NewPointStartsFromItsNearestNeighbourScaledByLift) {
  IlcStore s(2.0);
  std::vector<double> a(360, 0.0), b(360, 0.0);
  a[100] = 1e-3;
  b[100] = 5e-3;
  s.Put(0.017, 900.0, a);
  s.Put(0.0085, 400.0, b);
  const IlcPointCorrection* from = nullptr;
  const std::vector<double> c = s.Start(0.0125, 820.0, &from);
  ASSERT_NE(from, nullptr);
  EXPECT_EQ(from->rpm, 900.0);
  EXPECT_NEAR(c[100], 1e-3 * 12.5 / 17.0, 1e-12);
  EXPECT_EQ(IlcStore(2.0).Start(0.017, 900.0), std::vector<double>(360, 0.0));
}

TEST(IlcStoreTest, BadFilesNameTheProblem) {
  const std::string path = TempPath("bad.csv");
  {
    std::ofstream f(path);
    f << "# grid_deg = 4\nlift_mm,rpm\n17,900\n";
  }
  IlcStore s(2.0);
  try {
    s.Load(path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("grid_deg = 2"), std::string::npos) << e.what();
  }
  EXPECT_THROW(IlcStore(7.0), InputError);
  EXPECT_THROW(s.Put(0.017, 900.0, std::vector<double>(3)), InputError);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace digihyd
