#include "io/trc.h"

#include <fstream>

#include <catch2/catch.hpp>

#include "support/shared_data.h"

namespace stagecap {
namespace {

const char* kTrc =
    "PathFileType\t4\t(X/Y/Z)\ttest.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumF"
    "rames\n"
    "60\t60\t2\t2\tmm\t60\t0\t2\n"
    "Frame#\tTime\tRHip\t\t\tNeck\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n"
    "\n"
    "1\t0.0\t1000\t2000\t-500\t10\t20\t30\n"
    "2\t0.0166\t\t\t\t11\t21\t31\n";

std::filesystem::path Write(const std::string& name, const std::string& text) {
  const auto dir = testing::MakeTempDir("trc_" + name);
  std::ofstream(dir / name) << text;
  return dir / name;
}

TEST_CASE("TRC files parse with units and missing markers") {
  const TrcData trc = ReadTrc(Write("ok.trc", kTrc));
  CHECK(trc.data_rate_hz == 60);
  REQUIRE(trc.marker_names == std::vector<std::string>{"RHip", "Neck"});
  REQUIRE(trc.num_frames() == 2);
  CHECK(trc.frame_numbers == std::vector<int>{1, 2});
  REQUIRE(trc.positions[0][0].has_value());
  CHECK((*trc.positions[0][0] - Eigen::Vector3d(1.0, 2.0, -0.5)).norm() < 1e-12);
  CHECK_FALSE(trc.positions[1][0].has_value());
  CHECK((*trc.positions[1][1] - Eigen::Vector3d(0.011, 0.021, 0.031)).norm() < 1e-12);
  CHECK(trc.MarkerIndex("Neck") == 1);
  CHECK(trc.MarkerIndex("Nose") == -1);
}

TEST_CASE("malformed TRC files are rejected with file and line") {
  std::string short_row = kTrc;
  short_row += "3\t0.033\t1\t2\n";
  CHECK_THROWS_WITH(ReadTrc(Write("short.trc", short_row)),
                    Catch::Contains("short.trc:9") && Catch::Contains("columns"));
  CHECK_THROWS_WITH(ReadTrc(Write("notrc.trc", "hello\n")), Catch::Contains("notrc.trc:"));
  std::string bad_units = kTrc;
  bad_units.replace(bad_units.find("\tmm\t"), 4, "\tin\t");
  CHECK_THROWS_WITH(ReadTrc(Write("units.trc", bad_units)), Catch::Contains("units"));
  CHECK_THROWS_WITH(ReadTrc("/nonexistent.trc"), Catch::Contains("/nonexistent.trc"));
}

TEST_CASE("Pose2Sim's triangulation reads") {
  const auto dir = STAGECAP_REQUIRE_SHARED_DATA("real/pose2sim_single/pose2sim_3d");
  if (dir.empty()) return;
  const TrcData trc = ReadTrc(dir / "S00_P00_T01_BalancingTrial_0-100.trc");
  CHECK(trc.num_frames() == 100);
  CHECK(trc.marker_names.size() == 21);
  CHECK(trc.MarkerIndex("LWrist") == 20);
  CHECK(trc.frame_numbers.front() == 1);
}

}  // namespace
}  // namespace stagecap
