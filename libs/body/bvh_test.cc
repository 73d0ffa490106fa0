#include "body/bvh.h"

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

namespace stagecap {
namespace {

const char* kSmall = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 1 0 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 2 0 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 10 0 0 0 0 0 0 0
5 10 0 90 0 0 0 0 90
)";

TEST_CASE("BVH parses hierarchy, channels and motion") {
  const BvhClip clip = ParseBvh(kSmall, "small.bvh");
  REQUIRE(clip.joints.size() == 3);
  CHECK(clip.joints[2].name == "Arm_end");
  CHECK(clip.joints[2].end_site);
  CHECK(clip.num_channels == 9);
  CHECK(clip.joints[1].first_channel == 6);
  CHECK(clip.num_frames() == 2);
  CHECK(clip.frame_time_s == Approx(0.0333333));
  std::vector<Eigen::Matrix3d> R;
  std::vector<Eigen::Vector3d> p;
  clip.ForwardKinematics(0, &R, &p);
  CHECK((p[2] - Eigen::Vector3d(3, 10, 0)).norm() < 1e-12);
  // Frame 1: hips rotate 90 deg about z (arm points +y), arm another 90 about z.
  clip.ForwardKinematics(1, &R, &p);
  CHECK((p[0] - Eigen::Vector3d(5, 10, 0)).norm() < 1e-12);
  CHECK((p[1] - Eigen::Vector3d(5, 11, 0)).norm() < 1e-12);
  CHECK((p[2] - Eigen::Vector3d(3, 11, 0)).norm() < 1e-12);
  clip.ForwardKinematics(-1, &R, &p);  // rest
  CHECK((p[2] - Eigen::Vector3d(3, 0, 0)).norm() < 1e-12);
}

TEST_CASE("channel order matters: Z X Y differs from X Y Z") {
  const double v[3] = {30, 40, 50};
  const Eigen::Matrix3d a =
      BvhRotation({BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation}, v);
  const Eigen::Matrix3d b =
      BvhRotation({BvhChannel::kXrotation, BvhChannel::kYrotation, BvhChannel::kZrotation}, v);
  CHECK((a - b).norm() > 0.1);
  const Eigen::Matrix3d expected = (Eigen::AngleAxisd(30 * M_PI / 180, Eigen::Vector3d::UnitZ()) *
                                    Eigen::AngleAxisd(40 * M_PI / 180, Eigen::Vector3d::UnitX()) *
                                    Eigen::AngleAxisd(50 * M_PI / 180, Eigen::Vector3d::UnitY()))
                                       .toRotationMatrix();
  CHECK((a - expected).norm() < 1e-12);
}

TEST_CASE("BVH write/read round trip") {
  const BvhClip clip = ParseBvh(kSmall, "small.bvh");
  const BvhClip again = ParseBvh(FormatBvh(clip), "again.bvh");
  REQUIRE(again.joints.size() == clip.joints.size());
  for (size_t j = 0; j < clip.joints.size(); ++j) {
    CHECK(again.joints[j].name == clip.joints[j].name);
    CHECK(again.joints[j].channels == clip.joints[j].channels);
    CHECK((again.joints[j].offset - clip.joints[j].offset).norm() < 1e-9);
  }
  CHECK((again.frames - clip.frames).norm() < 1e-5);
}

TEST_CASE("a BVH file with more complete rows than its Frames: line reads them all") {
  // Debian's Boxing_Toes.bvh (assimp-testmodels) holds one row more than it
  // declares; Blender reads every row, and so do we (with a warning).
  const BvhClip clip = ParseBvh(std::string(kSmall) + "7 10 0 0 0 0 0 0 0\n", "extra.bvh");
  REQUIRE(clip.num_frames() == 3);
  CHECK(clip.frames(2, 0) == 7);
  CHECK(clip.frames(1, 8) == 90);
}

TEST_CASE("malformed BVH files get one clear error with file and line") {
  std::string s = kSmall;
  auto error = [](const std::string& text) {
    try {
      ParseBvh(text, "bad.bvh");
    } catch (const BvhError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  SECTION("missing MOTION") {
    CHECK_THAT(error(s.substr(0, s.find("MOTION"))),
               Catch::Contains("bad.bvh") && Catch::Contains("MOTION"));
  }
  SECTION("wrong channel count in a frame") {
    std::string t = s;
    t.replace(t.find("0 10 0 0 0 0 0 0 0"), 18, "0 10 0 0 0 0 0 0");
    CHECK_THAT(error(t), Catch::Contains("bad.bvh:20") && Catch::Contains("frame 1"));
  }
  SECTION("too many values") {
    std::string t = s + "1 2 3\n";
    CHECK_THAT(error(t), Catch::Contains("extra data after 2 frames") &&
                             Catch::Contains("a row of 3 values"));
    CHECK_THAT(error(s + "1 2 3 4 5 6 7 8 9 x\n"), Catch::Contains("extra data after 3 frames"));
  }
  SECTION("a frame count the file cannot hold") {
    std::string t = s;
    t.replace(t.find("Frames: 2"), 9, "Frames: 99999999999");
    CHECK_THAT(error(t), Catch::Contains("cannot fit"));
    t = s;
    t.replace(t.find("Frames: 2"), 9, "Frames: 1e300");
    CHECK_THAT(error(t), Catch::Contains("cannot fit"));
  }
  SECTION("truncated motion") {
    CHECK_THAT(error(s.substr(0, s.rfind("5 10"))),
               Catch::Contains("truncated") && Catch::Contains("frame 2"));
  }
  SECTION("bad number and channel name") {
    std::string t = s;
    t.replace(t.find("OFFSET 1 0 0"), 12, "OFFSET 1 x 0");
    CHECK_THAT(error(t), Catch::Contains("bad.bvh:8") && Catch::Contains("'x'"));
    std::string u = s;
    u.replace(u.find("Xrotation Yrotation Zrotation"), 9, "Wrotation");
    CHECK_THAT(error(u), Catch::Contains("Wrotation"));
  }
  CHECK_THROWS_WITH(ReadBvh("/nonexistent/clip.bvh"), Catch::Contains("/nonexistent/clip.bvh"));
}

}  // namespace
}  // namespace stagecap
