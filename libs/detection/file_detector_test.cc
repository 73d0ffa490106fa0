#include "detection/file_detector.h"

#include <catch2/catch.hpp>

#include "io/pose_jsonl.h"
#include "support/shared_data.h"

using namespace stagecap;

TEST_CASE("FileDetector returns the recorded joints of a camera and frame") {
  const auto dir = testing::MakeTempDir("file_detector");
  const auto path = dir / "cam0.jsonl";
  {
    PoseFileWriter w(path);
    PoseFrame f;
    f.frame = 0;
    f.joints["neck"] = Eigen::Vector3d(10, 20, 0.9);
    w.Write(f);
    f.frame = 2;  // frame 1 has no line
    f.joints["l_wrist"] = Eigen::Vector3d(30, 40, 0.5);
    f.joints["not_a_joint"] = Eigen::Vector3d(1, 1, 1);
    w.Write(f);
  }
  FileDetector detector({path});
  auto d0 = detector.Detect({0, 0, {}, {}});
  REQUIRE(d0.person_found);
  CHECK(d0.joints[static_cast<int>(CanonicalJoint::kNeck)].uv_px.x() == 10);
  CHECK(d0.joints[static_cast<int>(CanonicalJoint::kNeck)].confidence == Approx(0.9));
  CHECK(d0.joints[static_cast<int>(CanonicalJoint::kLWrist)].confidence == 0);
  CHECK_FALSE(detector.Detect({0, 1, {}, {}}).person_found);
  auto d2 = detector.Detect({0, 2, {}, {}});
  CHECK(d2.joints[static_cast<int>(CanonicalJoint::kLWrist)].uv_px.y() == 40);
  CHECK_FALSE(detector.Detect({0, 3, {}, {}}).person_found);
  CHECK_FALSE(detector.Detect({1, 0, {}, {}}).person_found);

  // Round trip through the session layout.
  const PoseFrame back = ToPoseFrame(d2, 2, 0);
  CHECK(back.joints.size() == 2);
  CHECK(back.joints.at("l_wrist").z() == Approx(0.5));
}

TEST_CASE("FileDetector names a malformed file") {
  const auto dir = testing::MakeTempDir("file_detector_bad");
  const auto path = dir / "cam0.jsonl";
  std::ofstream(path) << "{\"frame\": 0, \"joints\": \n";
  try {
    FileDetector detector({path});
    FAIL("no exception");
  } catch (const DetectorError& e) {
    CHECK_THAT(e.what(), Catch::Contains("cam0.jsonl"));
  }
}

TEST_CASE("OpenPose BODY_25B maps to canonical joints with neck = mid-shoulder") {
  std::vector<Keypoint2d> k(25);
  const auto& names = KeypointNames(KeypointLayout::kBody25B);
  auto set = [&](const std::string& name, double u, double v) {
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i] == name) k[i] = {Eigen::Vector2d(u, v), 0.8};
    }
  };
  set("LShoulder", 100, 100);
  set("RShoulder", 60, 100);
  set("Neck", 80, 70);  // BODY_25B: upper neck, not used for "neck"
  set("LHip", 95, 200);
  set("RHip", 65, 200);
  set("LBigToe", 100, 400);
  auto j = CanonicalFromOpenPose(k, KeypointLayout::kBody25B);
  CHECK(j[static_cast<int>(CanonicalJoint::kNeck)].uv_px.y() == Approx(100));
  CHECK(j[static_cast<int>(CanonicalJoint::kPelvis)].uv_px.x() == Approx(80));
  CHECK(j[static_cast<int>(CanonicalJoint::kChest)].uv_px.y() == Approx(200 - 100 * 2.0 / 3));
  CHECK(j[static_cast<int>(CanonicalJoint::kLToe)].uv_px.y() == Approx(400));
  CHECK(j[static_cast<int>(CanonicalJoint::kHead)].confidence == 0);  // ears missing
}
