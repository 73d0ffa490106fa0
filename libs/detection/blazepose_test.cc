#include "detection/blazepose.h"

#include <cmath>
#include <fstream>
#include <numbers>

#include <catch2/catch.hpp>
#include <opencv2/videoio.hpp>

#include "core/options.h"
#include "detection/file_detector.h"
#include "io/openpose.h"
#include "support/shared_data.h"

using namespace stagecap;
using namespace stagecap::blazepose;

namespace {

const std::filesystem::path kModelDir = STAGECAP_MODEL_DIR_FOR_TESTS;

bool ModelsPresent() {
  const bool ok = std::filesystem::exists(kModelDir / "pose_landmark_lite.onnx") &&
                  std::filesystem::exists(kModelDir / "pose_detection.onnx");
  if (!ok) {
    std::cout << "SKIPPED: BlazePose models absent in " << kModelDir
              << " (detection_models step did not run or npm was unreachable)\n";
  }
  return ok;
}

Eigen::Vector2d Apply(const cv::Matx23d& m, double x, double y) {
  return {m(0, 0) * x + m(0, 1) * y + m(0, 2), m(1, 0) * x + m(1, 1) * y + m(1, 2)};
}

}  // namespace

TEST_CASE("pose detector anchors follow MediaPipe's SSD layout") {
  const auto a = GenerateAnchors(224);
  REQUIRE(a.size() == 2254);  // 28^2 * 2 + 14^2 * 2 + 7^2 * 6
  CHECK(a[0].x() == Approx(0.5 / 28));
  CHECK(a[1].x() == Approx(0.5 / 28));  // 2 anchors per cell
  CHECK(a[2].x() == Approx(1.5 / 28));
  CHECK(a[1568].x() == Approx(0.5 / 14));  // first stride-16 anchor
  CHECK(a[1960].x() == Approx(0.5 / 7));   // first stride-32 anchor, 6 per cell
  CHECK(a[1965].x() == Approx(0.5 / 7));
  CHECK(a[1966].x() == Approx(1.5 / 7));
  CHECK(a.back().y() == Approx(6.5 / 7));
}

TEST_CASE("boxes decode relative to their anchor and merge by weighted NMS") {
  const auto anchors = GenerateAnchors(224);
  std::vector<float> raw(anchors.size() * 12, 0.f), logits(anchors.size(), -20.f);
  // Anchor 100 and 102 (neighbouring cells) fire on one person, 2000 on another.
  auto fire = [&](int i, float dx, float logit) {
    logits[i] = logit;
    raw[i * 12 + 0] = dx;
    raw[i * 12 + 2] = 40;
    raw[i * 12 + 3] = 40;
    raw[i * 12 + 4] = dx;   // keypoint 0 at the box centre
    raw[i * 12 + 7] = -30;  // keypoint 1 above it
  };
  fire(100, 2, 3.f);
  fire(102, -2, 1.f);
  fire(2000, 0, 2.f);
  auto boxes = DecodeBoxes(raw.data(), logits.data(), anchors, 224, 0.5);
  REQUIRE(boxes.size() == 3);
  CHECK(boxes[0].center.x() == Approx(anchors[100].x() + 2.0 / 224));
  CHECK(boxes[0].size.x() == Approx(40.0 / 224));
  CHECK(boxes[0].keypoints[1].y() == Approx(anchors[100].y() - 30.0 / 224));
  CHECK(boxes[0].score == Approx(1 / (1 + std::exp(-3.0))));

  auto merged = WeightedNms(boxes, 0.3);
  REQUIRE(merged.size() == 2);
  const double w0 = boxes[0].score, w1 = boxes[1].score;
  CHECK(merged[0].score == Approx(w0));  // the best box's score
  CHECK(merged[0].center.x() ==
        Approx((w0 * boxes[0].center.x() + w1 * boxes[1].center.x()) / (w0 + w1)));
  CHECK(merged[1].center.x() == Approx(boxes[2].center.x()));
}

TEST_CASE("ROI from alignment points: centre, side, upright rotation") {
  // Upright: the scale point straight above the hips -> rotation 0.
  auto up = RoiFromAlignmentPoints({320, 300}, {320, 200}, 1.25);
  CHECK(up.center_px.x() == Approx(320));
  CHECK(up.side_px == Approx(2 * 100 * 1.25));
  CHECK(up.rotation_rad == Approx(0).margin(1e-12));
  // Lying with the head to the image's right: the crop's "up" must point right.
  auto right = RoiFromAlignmentPoints({320, 300}, {420, 300}, 1.25);
  CHECK(right.rotation_rad == Approx(std::numbers::pi / 2));
  const auto m = CropToImage(right, 256);
  const Eigen::Vector2d top = Apply(m, 127.5, 0);  // top-centre of the crop
  CHECK(top.x() > 320 + 100);
  CHECK(top.y() == Approx(300).margin(1e-9));
  // Upside down.
  auto down = RoiFromAlignmentPoints({320, 300}, {320, 400}, 1.0);
  CHECK(std::abs(down.rotation_rad) == Approx(std::numbers::pi));
}

TEST_CASE("ROI from a projected skeleton covers it, upright along pelvis -> neck") {
  std::array<Joint2d, kNumCanonicalJoints> j{};
  auto set = [&](CanonicalJoint c, double u, double v) {
    j[static_cast<int>(c)] = {Eigen::Vector2d(u, v), 1.0};
  };
  CHECK_FALSE(RoiFromJoints(j).has_value());
  // Lying on its side, head to the image's left.
  set(CanonicalJoint::kPelvis, 300, 200);
  set(CanonicalJoint::kNeck, 200, 200);
  set(CanonicalJoint::kLAnkle, 480, 210);  // farthest joint: 180 px away
  const auto roi = RoiFromJoints(j, 1.25);
  REQUIRE(roi);
  CHECK(roi->center_px.x() == 300);
  CHECK(roi->side_px == Approx(2 * std::hypot(180, 10) * 1.25));
  CHECK(roi->rotation_rad == Approx(-std::numbers::pi / 2));
  const Eigen::Vector2d top = Apply(CropToImage(*roi, 256), 127.5, 0);
  CHECK(top.x() < 200);  // the crop's top is towards the head
}

TEST_CASE("crop and letterbox maps keep pixel centres") {
  PersonRoi roi{{100, 50}, 256, 0};
  const auto m = CropToImage(roi, 256);  // 1:1, no rotation
  const Eigen::Vector2d c = Apply(m, 127.5, 127.5);
  CHECK(c.x() == Approx(100));
  CHECK(c.y() == Approx(50));
  CHECK(Apply(m, 0, 0).x() == Approx(100 - 127.5));

  // 640x480 into 224: scale 640/224, 28 px (input) of padding at the top.
  const auto l = LetterboxToImage({640, 480}, 224);
  const Eigen::Vector2d centre = Apply(l, 111.5, 111.5);
  CHECK(centre.x() == Approx(319.5));
  CHECK(centre.y() == Approx(239.5));
  const double k = 640.0 / 224;
  const Eigen::Vector2d first = Apply(l, 0, 28);  // first input pixel of the image rows
  CHECK(first.y() == Approx(0.5 * k - 0.5));
}

TEST_CASE("BlazePose points map to canonical joints") {
  std::array<Joint2d, 33> p{};
  for (int i = 0; i < 33; ++i) p[i] = {Eigen::Vector2d(i, 2 * i), 0.9};
  p[12].confidence = 0.3;
  const auto j = CanonicalFromBlazePose(p);
  const auto& neck = j[static_cast<int>(CanonicalJoint::kNeck)];
  CHECK(neck.uv_px.x() == Approx(11.5));  // mid-shoulder (11, 12)
  CHECK(neck.confidence == Approx(0.3));
  CHECK(j[static_cast<int>(CanonicalJoint::kLWrist)].uv_px.x() == 15);
  CHECK(j[static_cast<int>(CanonicalJoint::kRAnkle)].uv_px.x() == 28);
  CHECK(j[static_cast<int>(CanonicalJoint::kLToe)].uv_px.x() == 31);           // left foot index
  CHECK(j[static_cast<int>(CanonicalJoint::kHead)].uv_px.x() == Approx(7.5));  // mid-ear
  CHECK(j[static_cast<int>(CanonicalJoint::kPelvis)].uv_px.x() == Approx(23.5));
}

TEST_CASE("bad models fail at construction with the file named") {
  const auto dir = testing::MakeTempDir("blazepose_bad");
  BlazePoseOptions options;
  options.landmark_model_path = dir / "missing.onnx";
  options.detector_model_path = dir / "missing_detector.onnx";
  try {
    BlazePoseDetector d(options);
    FAIL("no exception for a missing model");
  } catch (const DetectorError& e) {
    CHECK_THAT(e.what(), Catch::Contains("missing.onnx") && Catch::Contains("not found"));
  }

  const auto corrupt = dir / "corrupt.onnx";
  {
    std::ofstream out(corrupt, std::ios::binary);
    for (int i = 0; i < 4096; ++i) out.put(static_cast<char>((i * 7919) & 0xff));
  }
  options.landmark_model_path = corrupt;
  try {
    BlazePoseDetector d(options);
    FAIL("no exception for a corrupt model");
  } catch (const DetectorError& e) {
    CHECK_THAT(e.what(), Catch::Contains("corrupt.onnx") && Catch::Contains("cannot be read"));
  }

  options.min_presence = 2;
  CHECK_THROWS_AS(BlazePoseDetector(options), OptionsError);
}

TEST_CASE("a model of the wrong input size is rejected at start-up") {
  if (!ModelsPresent()) return;
  // The person detector (224 px) where the landmark model (256 px) belongs.
  BlazePoseOptions options = BlazePoseOptionsFor(BlazePoseModel::kLite, kModelDir);
  options.landmark_model_path = kModelDir / "pose_detection.onnx";
  try {
    BlazePoseDetector d(options);
    FAIL("no exception");
  } catch (const DetectorError& e) {
    CHECK_THAT(e.what(), Catch::Contains("pose_detection.onnx") && Catch::Contains("landmark"));
  }
  // The right model, configured for the wrong size.
  options = BlazePoseOptionsFor(BlazePoseModel::kLite, kModelDir);
  options.landmark_input_px = 224;
  CHECK_THROWS_AS(BlazePoseDetector(options), DetectorError);
}

TEST_CASE("an image without a person gives no detection") {
  if (!ModelsPresent()) return;
  BlazePoseDetector detector(BlazePoseOptionsFor(BlazePoseModel::kLite, kModelDir));
  cv::Mat grey(480, 640, CV_8UC3, cv::Scalar(128, 128, 128));
  auto result = detector.Detect({0, 0, grey, std::nullopt});
  CHECK_FALSE(result.person_found);
  CHECK(result.used_person_detector);
  CHECK_THROWS_AS(detector.Detect({0, 0, cv::Mat(), std::nullopt}), DetectorError);
}

TEST_CASE("BlazePose agrees with OpenPose on a Pose2Sim frame") {
  const auto root = STAGECAP_REQUIRE_SHARED_DATA("real/pose2sim_single");
  if (root.empty() || !ModelsPresent()) return;
  cv::VideoCapture video((root / "videos/cam01.mp4").string());
  REQUIRE(video.isOpened());
  cv::Mat image;
  REQUIRE(video.read(image));
  const auto people = ReadOpenPoseJson(root / "openpose_2d_associated/cam01_json/cam01.0000.json");
  REQUIRE_FALSE(people.empty());
  const auto openpose = CanonicalFromOpenPose(people[0].keypoints, KeypointLayout::kBody25B);

  BlazePoseDetector detector(BlazePoseOptionsFor(BlazePoseModel::kFull, kModelDir));
  ViewTracker view(detector);
  auto first = view.Detect({0, 0, image, std::nullopt});
  REQUIRE(first.person_found);
  CHECK(first.used_person_detector);
  auto tracked = view.Detect({0, 0, image, std::nullopt});  // same frame, from the ROI
  REQUIRE(tracked.person_found);
  CHECK_FALSE(tracked.used_person_detector);

  const auto& op = openpose;
  const double torso = (op[static_cast<int>(CanonicalJoint::kNeck)].uv_px -
                        op[static_cast<int>(CanonicalJoint::kPelvis)].uv_px)
                           .norm();
  REQUIRE(torso > 50);
  for (auto joint : {CanonicalJoint::kLShoulder, CanonicalJoint::kRShoulder, CanonicalJoint::kLHip,
                     CanonicalJoint::kRHip, CanonicalJoint::kLKnee, CanonicalJoint::kRKnee,
                     CanonicalJoint::kLAnkle, CanonicalJoint::kRAnkle}) {
    const int j = static_cast<int>(joint);
    INFO(JointName(joint));
    REQUIRE(op[j].confidence > 0);
    // Left stays left: a mirrored mapping would be a torso width off.
    CHECK((tracked.joints[j].uv_px - op[j].uv_px).norm() < 0.2 * torso);
  }
}
