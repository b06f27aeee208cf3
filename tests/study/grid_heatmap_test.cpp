#include "study/grid_heatmap.h"

#include <cmath>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "core/gnuplot.h"

namespace digihyd {
namespace {

TEST(GridHeatmapTest, OneCellPerPointBlankWhereNoPoint) {
  // Three points on a 2 x 2 layout: (8.5 mm, 400 rpm) and (17 mm, 900 rpm) by two load pairs.
  const std::vector<OperatingPoint> points = {
      {8.5, 400.0, 0.0, 22.0}, {17.0, 900.0, 0.0, 22.0}, {17.0, 900.0, 2.8, 28.0}};
  const HeatmapSpec spec{"test", "mm", 0.5, "/tmp/x.png"};
  const std::string s = GridHeatmapScript(points, {0.25, 0.75, NAN}, spec);
  EXPECT_NE(s.find("\"8.5 mm\\n400 rpm\" 0"), std::string::npos) << s;
  EXPECT_NE(s.find("\"17 mm\\n900 rpm\" 1"), std::string::npos) << s;
  EXPECT_NE(s.find("\"2.8 / 28 MPa\" 1"), std::string::npos) << s;
  EXPECT_NE(s.find("0 0 0.25\n"), std::string::npos) << s;
  EXPECT_NE(s.find("1 0 0.75\n"), std::string::npos) << s;
  EXPECT_NE(s.find("0 1 NaN\n"), std::string::npos) << s;  // no point there
  EXPECT_NE(s.find("1 1 NaN\n"), std::string::npos) << s;  // a NaN value
  EXPECT_NE(s.find("set cbrange [0:1]"), std::string::npos) << s;
}

TEST(GridHeatmapTest, GnuplotDrawsIt) {
  if (!GnuplotAvailable()) GTEST_SKIP() << "gnuplot not installed";
  const std::string png = (std::filesystem::temp_directory_path() / "digihyd-heatmap.png").string();
  std::filesystem::remove(png);
  const HeatmapSpec spec{"worst max |e|", "mm", 0.5, png};
  std::string err;
  ASSERT_TRUE(RunGnuplot(
      GridHeatmapScript({{8.5, 400.0, 0.0, 22.0}, {17.0, 900.0, 2.8, 28.0}}, {0.3, 0.9}, spec),
      &err))
      << err;
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
  std::filesystem::remove(png);
}

}  // namespace
}  // namespace digihyd
