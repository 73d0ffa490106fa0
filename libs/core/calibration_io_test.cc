#include "core/calibration_io.h"

#include <fstream>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>

#include "core/camera_ring.h"
#include "support/shared_data.h"

namespace stagecap {
namespace {

std::vector<Camera> TestCameras() {
  CameraRingOptions o;
  o.num_cameras = 3;
  o.distortion = {-0.1234567890123, 0.0456, 1e-4, -2.5e-5, 0.001};
  auto cams = MakeCameraRing(o);
  cams[1].distortion[4] = 0.0;  // 4-coefficient camera
  cams[2].model = CameraModel::kFisheye;
  cams[2].distortion = {0.01, -0.002, 0.0003, -0.00001, 0.0};
  cams[0].name = "left \"A\"";
  return cams;
}

void WriteText(const std::filesystem::path& path, const std::string& text) {
  std::ofstream(path) << text;
}

const char* kGoodCamera = R"(
[cam_01]
name = "cam_01"
size = [ 640, 480 ]
matrix = [ [ 500.0, 0.0, 320.0 ], [ 0.0, 500.0, 240.0 ], [ 0.0, 0.0, 1.0 ] ]
distortions = [ 0.0, 0.0, 0.0, 0.0 ]
rotation = [ 0.0, 0.0, 0.0 ]
translation = [ 0.0, 0.0, 3.0 ]
fisheye = false
)";

std::string ErrorOf(const std::string& text) {
  try {
    ParseCalibrationToml(text, "bad.toml");
  } catch (const CalibrationError& e) {
    return e.what();
  }
  return "no error";
}

TEST_CASE("calibration.toml round trip is exact") {
  const auto cams = TestCameras();
  const auto dir = testing::MakeTempDir("calibration_round_trip");
  WriteCalibrationToml(cams, dir / "calibration.toml");
  const auto back = ReadCalibrationToml(dir / "calibration.toml");
  REQUIRE(back.size() == cams.size());
  for (size_t i = 0; i < cams.size(); ++i) {
    CHECK(back[i].name == cams[i].name);
    CHECK(back[i].width == cams[i].width);
    CHECK(back[i].height == cams[i].height);
    CHECK(back[i].fx == cams[i].fx);
    CHECK(back[i].fy == cams[i].fy);
    CHECK(back[i].cx == cams[i].cx);
    CHECK(back[i].cy == cams[i].cy);
    CHECK(back[i].model == cams[i].model);
    CHECK(back[i].distortion == cams[i].distortion);
    CHECK(back[i].cam_from_world.translation == cams[i].cam_from_world.translation);
    CHECK((back[i].cam_from_world.RotationMatrix() - cams[i].cam_from_world.RotationMatrix())
              .cwiseAbs()
              .maxCoeff() < 1e-15);
  }
  // A second cycle is stable: the values read back write the same file again
  // to within rounding of the rotation.
  const auto again = ParseCalibrationToml(FormatCalibrationToml(back), "again");
  for (size_t i = 0; i < cams.size(); ++i) {
    CHECK((again[i].cam_from_world.RotationMatrix() - cams[i].cam_from_world.RotationMatrix())
              .cwiseAbs()
              .maxCoeff() < 1e-15);
    CHECK(again[i].cam_from_world.translation == cams[i].cam_from_world.translation);
  }
}

TEST_CASE("cameras keep file order, not key order") {
  std::string text = kGoodCamera;
  std::string second = kGoodCamera;
  second.replace(second.find("[cam_01]"), 8, "[cam_00]");
  second.replace(second.find("\"cam_01\""), 8, "\"zeta\"");
  const auto cams = ParseCalibrationToml(text + second, "order.toml");
  REQUIRE(cams.size() == 2);
  CHECK(cams[0].name == "cam_01");
  CHECK(cams[1].name == "zeta");
}

TEST_CASE("Pose2Sim's Calib_qualisys.toml imports") {
  const auto path =
      STAGECAP_REQUIRE_SHARED_DATA("real/pose2sim_single/calibration/Calib_qualisys.toml");
  if (path.empty()) return;
  const auto cams = ReadCalibration(path);
  REQUIRE(cams.size() == 4);
  CHECK(cams[0].name == "cam_01");
  CHECK(cams[3].name == "cam_04");
  CHECK(cams[0].width == 1088);
  CHECK(cams[0].height == 1920);
  CHECK(cams[0].fx == Approx(1681.244873046875));
  CHECK(cams[0].cy == Approx(948.137390140625));
  CHECK(cams[0].distortion[0] == Approx(-0.000721609375));
  CHECK(cams[0].distortion[4] == 0.0);
  CHECK(cams[2].cam_from_world.translation.z() == Approx(4.353514870000001));
  CHECK((cams[1].cam_from_world.RotationRodrigues() -
         Eigen::Vector3d(1.34975875, 1.5963809099999993, -1.1983285799999999))
            .norm() < 1e-12);
  // Cameras stand a few metres from the origin and look towards it.
  for (const Camera& c : cams) {
    CHECK(c.CenterWorld().norm() > 2.0);
    CHECK(c.CenterWorld().norm() < 8.0);
    CHECK((c.cam_from_world * Eigen::Vector3d::Zero()).z() > 0.0);
  }
}

TEST_CASE("bad calibration files name the file, camera and field") {
  auto replace = [](std::string s, const std::string& from, const std::string& to) {
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const std::string good = kGoodCamera;
  CHECK(ErrorOf(good) == "no error");

  SECTION("missing field") {
    const std::string e = ErrorOf(replace(good, "translation = [ 0.0, 0.0, 3.0 ]\n", ""));
    CHECK_THAT(e, Catch::Contains("bad.toml") && Catch::Contains("[cam_01].translation") &&
                      Catch::Contains("missing"));
  }
  SECTION("non-3x3 matrix") {
    const std::string e = ErrorOf(replace(good, "[ 0.0, 0.0, 1.0 ] ]", "]"));
    CHECK_THAT(e, Catch::Contains("[cam_01].matrix") && Catch::Contains("3 rows"));
    const std::string e2 = ErrorOf(replace(good, "[ 0.0, 500.0, 240.0 ]", "[ 0.0, 500.0 ]"));
    CHECK_THAT(e2, Catch::Contains("[cam_01].matrix[1]") && Catch::Contains("3 numbers"));
  }
  SECTION("wrong type") {
    const std::string e = ErrorOf(replace(good, "fisheye = false", "fisheye = \"no\""));
    CHECK_THAT(e, Catch::Contains("[cam_01].fisheye") && Catch::Contains("string"));
    const std::string e2 = ErrorOf(replace(good, "[ 0.0, 0.0, 3.0 ]", "[ 0.0, \"x\", 3.0 ]"));
    CHECK_THAT(e2, Catch::Contains("[cam_01].translation[1]") && Catch::Contains("number"));
    const std::string e3 = ErrorOf(replace(good, "size = [ 640, 480 ]", "size = 640"));
    CHECK_THAT(e3, Catch::Contains("[cam_01].size") && Catch::Contains("array"));
  }
  SECTION("invalid values") {
    CHECK_THAT(ErrorOf(replace(good, "[ 640, 480 ]", "[ 640.5, 480 ]")),
               Catch::Contains("[cam_01].size[0]"));
    CHECK_THAT(ErrorOf(replace(good, "[ 500.0, 0.0, 320.0 ]", "[ -5.0, 0.0, 320.0 ]")),
               Catch::Contains("cam_01") && Catch::Contains("focal"));
    CHECK_THAT(ErrorOf(replace(good, "[ 500.0, 0.0, 320.0 ]", "[ 500.0, 2.0, 320.0 ]")),
               Catch::Contains("skew"));
    CHECK_THAT(ErrorOf(replace(good, "[ 0.0, 0.0, 0.0, 0.0 ]", "[ 0.0, 0.0, 0.0 ]")),
               Catch::Contains("[cam_01].distortions"));
  }
  SECTION("syntax error and empty file") {
    CHECK_THAT(ErrorOf("[cam_01\nname = 1"),
               Catch::Contains("bad.toml:1") && Catch::Contains("syntax"));
    CHECK_THAT(ErrorOf("[metadata]\nadjusted = false\n"), Catch::Contains("no camera"));
  }
  SECTION("duplicate names") {
    std::string two = good + replace(good, "[cam_01]", "[cam_02]");
    CHECK_THAT(ErrorOf(two), Catch::Contains("duplicate"));
  }
  SECTION("missing file") {
    CHECK_THROWS_WITH(ReadCalibrationToml("/nonexistent/calib.toml"),
                      Catch::Contains("/nonexistent/calib.toml"));
    CHECK_THROWS_WITH(ReadCalibration("/tmp/calib.ini"),
                      Catch::Contains("unknown calibration format"));
  }
}

TEST_CASE("OpenCV FileStorage calibrations import") {
  const auto dir = testing::MakeTempDir("opencv_calibration");
  cv::Mat K = (cv::Mat_<double>(3, 3) << 800, 0, 320, 0, 810, 240, 0, 0, 1);
  cv::Mat D = (cv::Mat_<double>(1, 5) << -0.2, 0.05, 0.001, -0.002, 0.01);

  SECTION("single camera as written by OpenCV's calibration sample") {
    {
      cv::FileStorage fs((dir / "cam.yml").string(), cv::FileStorage::WRITE);
      fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << K
         << "distortion_coefficients" << D;
      fs << "rvec" << cv::Mat((cv::Mat_<double>(3, 1) << 0.1, -0.2, 0.3));
      fs << "tvec" << cv::Mat((cv::Mat_<double>(3, 1) << 1, 2, 3));
    }
    const auto cams = ReadCalibration(dir / "cam.yml");
    REQUIRE(cams.size() == 1);
    CHECK(cams[0].width == 640);
    CHECK(cams[0].fy == 810);
    CHECK(cams[0].distortion[4] == 0.01);
    CHECK((cams[0].cam_from_world.RotationRodrigues() - Eigen::Vector3d(0.1, -0.2, 0.3)).norm() <
          1e-12);
    CHECK(cams[0].cam_from_world.translation == Eigen::Vector3d(1, 2, 3));
  }
  SECTION("stereo intrinsics + extrinsics, XML, size given by the caller") {
    cv::Mat R = (cv::Mat_<double>(3, 3) << 0, -1, 0, 1, 0, 0, 0, 0, 1);
    {
      cv::FileStorage fs((dir / "stereo.xml").string(), cv::FileStorage::WRITE);
      fs << "M1" << K << "D1" << D << "M2" << K << "D2" << D << "R" << R << "T"
         << cv::Mat((cv::Mat_<double>(3, 1) << -0.1, 0, 0));
    }
    CHECK_THROWS_WITH(ReadCalibration(dir / "stereo.xml"), Catch::Contains("image size"));
    const auto cams = ReadCalibration(dir / "stereo.xml", Eigen::Vector2i(640, 480));
    REQUIRE(cams.size() == 2);
    CHECK(cams[0].cam_from_world.translation.norm() == 0);
    CHECK((cams[1].CenterWorld() - Eigen::Vector3d(0, -0.1, 0)).norm() < 1e-12);
  }
  SECTION("unsupported distortion model and broken matrices are rejected") {
    {
      cv::FileStorage fs((dir / "rational.yml").string(), cv::FileStorage::WRITE);
      fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << K
         << "distortion_coefficients"
         << cv::Mat((cv::Mat_<double>(1, 8) << -0.2, 0.05, 0, 0, 0, 0.3, 0, 0));
    }
    CHECK_THROWS_WITH(
        ReadCalibration(dir / "rational.yml"),
        Catch::Contains("rational.yml") && Catch::Contains("distortion_coefficients"));
    {
      cv::FileStorage fs((dir / "k2x3.yml").string(), cv::FileStorage::WRITE);
      fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix"
         << cv::Mat::eye(2, 3, CV_64F);
    }
    CHECK_THROWS_WITH(ReadCalibration(dir / "k2x3.yml"),
                      Catch::Contains("camera_matrix") && Catch::Contains("3x3"));
    // Checked as YAML / JSON before OpenCV's parser (which spins on some
    // malformed YAML) sees them.
    WriteText(dir / "garbage.yml", "%YAML:1.0\nfoo: [1, 2\n");
    CHECK_THROWS_WITH(ReadCalibration(dir / "garbage.yml"),
                      Catch::Contains("garbage.yml") && Catch::Contains("invalid YAML at line"));
    WriteText(dir / "garbage.json", "{\"camera_matrix\": {\"rows\": 3, ");
    CHECK_THROWS_WITH(ReadCalibration(dir / "garbage.json"),
                      Catch::Contains("garbage.json") && Catch::Contains("invalid JSON"));
  }
  SECTION("JSON as written by OpenCV") {
    {
      cv::FileStorage fs((dir / "cam.json").string(), cv::FileStorage::WRITE);
      fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << K
         << "distortion_coefficients" << D;
    }
    const auto cams = ReadCalibration(dir / "cam.json");
    REQUIRE(cams.size() == 1);
    CHECK(cams[0].fx == 800);
    CHECK(cams[0].distortion[0] == -0.2);
  }
}

}  // namespace
}  // namespace stagecap
