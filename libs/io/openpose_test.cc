#include "io/openpose.h"

#include <fstream>

#include <catch2/catch.hpp>

#include "support/shared_data.h"

namespace stagecap {
namespace {

TEST_CASE("OpenPose JSON parses people and keypoints") {
  const auto dir = testing::MakeTempDir("openpose_json");
  std::ofstream(dir / "f.0001.json")
      << R"({"version":1.3,"people":[{"pose_keypoints_2d":[10,20,0.9, 0,0,0]},)"
      << R"({"pose_keypoints_2d":[1.5,2.5,0.5, 3,4,1]}]})";
  std::ofstream(dir / "f.0000.json") << R"({"people":[]})";
  const auto people = ReadOpenPoseJson(dir / "f.0001.json");
  REQUIRE(people.size() == 2);
  REQUIRE(people[0].keypoints.size() == 2);
  CHECK(people[0].keypoints[0].uv == Eigen::Vector2d(10, 20));
  CHECK(people[0].keypoints[0].confidence == 0.9);
  CHECK(people[0].keypoints[1].confidence == 0.0);
  CHECK(people[1].keypoints[0].uv == Eigen::Vector2d(1.5, 2.5));
  const auto seq = ReadOpenPoseDirectory(dir);
  REQUIRE(seq.frames.size() == 2);
  CHECK(seq.files[0].filename() == "f.0000.json");
  CHECK(seq.frames[0].empty());
}

TEST_CASE("malformed OpenPose JSON names the file and field") {
  const auto dir = testing::MakeTempDir("openpose_bad");
  std::ofstream(dir / "a.json") << R"({"people":[{"pose_keypoints_2d":[1,2]}]})";
  std::ofstream(dir / "b.json") << R"({"people": [ {)";
  std::ofstream(dir / "c.json") << R"({"people":[{"pose_keypoints_2d":[1,"x",1]}]})";
  CHECK_THROWS_WITH(ReadOpenPoseJson(dir / "a.json"),
                    Catch::Contains("a.json") && Catch::Contains("people[0].pose_keypoints_2d"));
  CHECK_THROWS_WITH(ReadOpenPoseJson(dir / "b.json"),
                    Catch::Contains("b.json") && Catch::Contains("JSON"));
  CHECK_THROWS_WITH(ReadOpenPoseJson(dir / "c.json"), Catch::Contains("c.json"));
  CHECK_THROWS_WITH(ReadOpenPoseDirectory(dir / "none"), Catch::Contains("none"));
}

TEST_CASE("layouts name their keypoints") {
  CHECK(KeypointNames(KeypointLayout::kBody25B).size() == 25);
  CHECK(KeypointNames(KeypointLayout::kBody25B)[17] == "Neck");
  CHECK(KeypointNames(KeypointLayout::kBody25)[1] == "Neck");
  CHECK(ParseKeypointLayout("body25b") == KeypointLayout::kBody25B);
  CHECK_THROWS_WITH(ParseKeypointLayout("coco"), Catch::Contains("coco"));
}

TEST_CASE("Pose2Sim's OpenPose keypoints read") {
  const auto dir =
      STAGECAP_REQUIRE_SHARED_DATA("real/pose2sim_single/openpose_2d_associated/cam01_json");
  if (dir.empty()) return;
  const auto seq = ReadOpenPoseDirectory(dir);
  REQUIRE(seq.frames.size() == 100);
  REQUIRE_FALSE(seq.frames[0].empty());
  CHECK(seq.frames[0][0].keypoints.size() == 25);
}

}  // namespace
}  // namespace stagecap
