#include "calibration/intrinsics.h"

#include <cmath>
#include <fstream>
#include <iostream>
#include <random>

#include <catch2/catch.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "calibration/extrinsics.h"
#include "core/calibration_io.h"
#include "sim/board_render.h"
#include "support/shared_data.h"
#include "core/random.h"

namespace stagecap {
namespace {

Camera TrueCamera() {
  Camera c;
  c.name = "cam_01";
  c.width = 640;
  c.height = 480;
  c.fx = 540;
  c.fy = 536;
  c.cx = 323.5;
  c.cy = 236.0;
  c.distortion = {-0.12, 0.03, 0.0005, -0.0003, 0};
  return c;
}

std::vector<BoardView> RenderViews(const Camera& cam, const BoardOptions& board, int count,
                                   std::uint64_t seed) {
  const auto poses = RandomBoardPoses(cam, board, count, 0.45, 0.9, 40, seed);
  REQUIRE(static_cast<int>(poses.size()) == count);
  std::vector<BoardView> views;
  for (size_t i = 0; i < poses.size(); ++i) {
    BoardRenderOptions ro;
    ro.seed = seed + i;
    const cv::Mat img = RenderBoard(cam, board, poses[i], ro);
    views.push_back({fmt::format("view_{:02d}", i), DetectBoard(img, board)});
  }
  return views;
}

}  // namespace

TEST_CASE("rendered chessboard corners are detected at their true sub-pixel positions") {
  const Camera cam = TrueCamera();
  BoardOptions board;  // 9x6, 25 mm
  const auto poses = RandomBoardPoses(cam, board, 3, 0.45, 0.8, 35, 7);
  REQUIRE(poses.size() == 3);
  for (const Rigid3d& pose : poses) {
    const BoardDetection det = DetectBoard(RenderBoard(cam, board, pose), board);
    REQUIRE(det.found);
    const auto truth = ProjectBoardCorners(cam, board, pose);
    REQUIRE(truth.size() == det.uv.size());
    // The chessboard's corner order may be reversed; match each corner to the nearest truth.
    std::vector<double> err;
    for (const auto& uv : det.uv) {
      double best = 1e9;
      for (const auto& [id, t] : truth) best = std::min(best, (uv - t).norm());
      err.push_back(best);
    }
    std::sort(err.begin(), err.end());
    CHECK(err[err.size() / 2] < 0.15);
    CHECK(err.back() < 0.5);
  }
}

TEST_CASE("intrinsics from rendered chessboard views recover the true camera") {
  const Camera truth = TrueCamera();
  BoardOptions board;
  const auto views = RenderViews(truth, board, 12, 100);
  IntrinsicsOptions opt;
  const IntrinsicsResult r = CalibrateIntrinsics("cam_01", views, board, opt);
  INFO(FormatIntrinsicsReport(r));
  CHECK(r.used_views >= 11);
  CHECK(r.rms_px < 0.3);
  CHECK(std::abs(r.camera.fx / truth.fx - 1) < 0.005);
  CHECK(std::abs(r.camera.fy / truth.fy - 1) < 0.005);
  CHECK(std::abs(r.camera.cx - truth.cx) < 2.0);
  CHECK(std::abs(r.camera.cy - truth.cy) < 2.0);
  CHECK(std::abs(r.camera.distortion[0] - truth.distortion[0]) < 0.02);
  CHECK(r.coverage > 0.3);
  // Undistortion agrees with the truth over the image.
  for (const Eigen::Vector2d& uv : {Eigen::Vector2d(100, 80), Eigen::Vector2d(540, 400)}) {
    const Eigen::Vector2d a = truth.NormalizedFromImage(uv), b = r.camera.NormalizedFromImage(uv);
    CHECK((a - b).norm() * truth.fx < 1.0);
  }
}

TEST_CASE("fisheye intrinsics from rendered views of a wide-angle camera") {
  Camera truth;
  truth.name = "cam_01";
  truth.width = 640;
  truth.height = 480;
  truth.fx = 262;
  truth.fy = 261;
  truth.cx = 321.5;
  truth.cy = 241.0;
  truth.model = CameraModel::kFisheye;
  truth.distortion = {0.03, -0.01, 0.004, -0.001, 0};
  BoardOptions board;
  const auto poses = RandomBoardPoses(truth, board, 12, 0.25, 0.45, 40, 77);
  REQUIRE(poses.size() == 12);
  std::vector<BoardView> views;
  for (size_t i = 0; i < poses.size(); ++i) {
    views.push_back(
        {fmt::format("view_{:02d}", i), DetectBoard(RenderBoard(truth, board, poses[i]), board)});
  }
  IntrinsicsOptions opt;
  opt.fisheye = true;
  const IntrinsicsResult r = CalibrateIntrinsics("cam_01", views, board, opt);
  INFO(FormatIntrinsicsReport(r));
  CHECK(r.camera.model == CameraModel::kFisheye);
  CHECK(r.used_views >= 10);
  CHECK(r.rms_px < 0.3);
  CHECK(std::abs(r.camera.fx / truth.fx - 1) < 0.01);
  CHECK(std::abs(r.camera.fy / truth.fy - 1) < 0.01);
  CHECK(std::abs(r.camera.cx - truth.cx) < 2.0);
  CHECK(std::abs(r.camera.cy - truth.cy) < 2.0);
  // The model explains the views as well as the truth does.
  CHECK(EvaluateIntrinsics(r.camera, views, board) < 0.3);
  CHECK(EvaluateIntrinsics(truth, views, board) < 0.3);
}

TEST_CASE("a view with corrupted corners is rejected as an outlier") {
  const Camera truth = TrueCamera();
  BoardOptions board;
  auto views = RenderViews(truth, board, 8, 700);
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 4.0);
  for (auto& uv : views[3].detection.uv) uv += DrawVector<2>(n, rng);
  const IntrinsicsResult r = CalibrateIntrinsics("cam_01", views, board, {});
  INFO(FormatIntrinsicsReport(r));
  REQUIRE(r.views.size() == 8);
  CHECK(r.views[3].rejected);
  for (int i = 0; i < 8; ++i) {
    if (i != 3) CHECK_FALSE(r.views[i].rejected);
  }
  CHECK(r.used_views == 7);
  CHECK(r.rms_px < 0.3);
  CHECK(std::abs(r.camera.fx / truth.fx - 1) < 0.005);
  CHECK(FormatIntrinsicsReport(r).find("rejected (outlier)") != std::string::npos);
}

TEST_CASE("intrinsics from rendered ChArUco views, partial views included") {
  const Camera truth = TrueCamera();
  BoardOptions board;
  board.type = BoardType::kCharuco;
  board.cols = 7;
  board.rows = 5;
  board.square_m = 0.04;
  board.marker_m = 0.03;
  const auto views = RenderViews(truth, board, 10, 300);
  int found = 0;
  for (const auto& v : views) found += v.detection.found;
  CHECK(found >= 9);
  const IntrinsicsResult r = CalibrateIntrinsics("cam_01", views, board, {});
  INFO(FormatIntrinsicsReport(r));
  CHECK(r.rms_px < 0.3);
  CHECK(std::abs(r.camera.fx / truth.fx - 1) < 0.005);
  CHECK(std::abs(r.camera.fy / truth.fy - 1) < 0.005);
  CHECK(std::abs(r.camera.cx - truth.cx) < 2.0);
  CHECK(std::abs(r.camera.cy - truth.cy) < 2.0);
  // ChArUco ids are absolute: a detected corner sits at its true projection.
  const auto poses = RandomBoardPoses(truth, board, 1, 0.5, 0.6, 20, 301);
  const BoardDetection det = DetectBoard(RenderBoard(truth, board, poses[0]), board);
  REQUIRE(det.found);
  const auto exact = ProjectBoardCorners(truth, board, poses[0]);
  for (size_t k = 0; k < det.ids.size(); ++k) {
    for (const auto& [id, uv] : exact) {
      if (id == det.ids[k]) CHECK((uv - det.uv[k]).norm() < 0.5);
    }
  }
}

TEST_CASE("views without a board are listed with a reason, and too few views is a clear error") {
  const Camera truth = TrueCamera();
  BoardOptions board;
  auto views = RenderViews(truth, board, 2, 500);
  views.push_back({"blank.png", DetectBoard(cv::Mat(480, 640, CV_8U, cv::Scalar(128)), board)});
  BoardOptions wrong = board;
  wrong.cols = 7;  // wrong board parameters: nothing found
  CHECK_FALSE(
      DetectBoard(RenderBoard(truth, board, RandomBoardPoses(truth, board, 1, 0.5, 0.6, 10, 3)[0]),
                  wrong)
          .found);
  try {
    CalibrateIntrinsics("cam_01", views, board, {});
    FAIL("expected a CalibrationError");
  } catch (const CalibrationError& e) {
    const std::string msg = e.what();
    CHECK(msg.find("only 2 of 3 views") != std::string::npos);
    CHECK(msg.find("at least 3") != std::string::npos);
  }
  views.push_back(RenderViews(truth, board, 1, 900)[0]);
  views.back().source = "view_extra";
  const IntrinsicsResult r = CalibrateIntrinsics("cam_01", views, board, {});
  REQUIRE(r.skipped.size() == 1);
  CHECK(r.skipped[0].first == "blank.png");
  CHECK(r.skipped[0].second.find("no 9x6 chessboard found") != std::string::npos);
  CHECK(FormatIntrinsicsReport(r).find("blank.png") != std::string::npos);
}

TEST_CASE("automatic frame selection from a board video keeps distinct views") {
  const Camera truth = TrueCamera();
  BoardOptions board;
  const auto dir = testing::MakeTempDir("board_video");
  const auto path = dir / "board.avi";
  // 8 distinct poses, each held for 6 frames, with blank frames between.
  const auto poses = RandomBoardPoses(truth, board, 8, 0.45, 0.9, 35, 40);
  REQUIRE(poses.size() == 8);
  {
    cv::VideoWriter w(path.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30,
                      cv::Size(truth.width, truth.height), true);
    REQUIRE(w.isOpened());
    cv::Mat bgr;
    for (const Rigid3d& p : poses) {
      cv::cvtColor(RenderBoard(truth, board, p), bgr, cv::COLOR_GRAY2BGR);
      for (int k = 0; k < 6; ++k) w.write(bgr);
      w.write(cv::Mat(truth.height, truth.width, CV_8UC3, cv::Scalar(90, 90, 90)));
    }
  }
  FrameSelectionOptions sel;
  sel.step = 1;
  int missing = 0;
  const auto views = SelectVideoFrames(path, board, sel, {}, &missing);
  CHECK(missing == 8);  // the blank frames
  // One view per distinct pose (the repeats are not kept).
  CHECK(views.size() >= 7);
  CHECK(views.size() <= 8);
  CHECK(views[0].source == "board.avi#0");
  const IntrinsicsResult r = CalibrateIntrinsics("cam_01", views, board, {});
  CHECK(std::abs(r.camera.fx / truth.fx - 1) < 0.01);
  sel.max_views = 3;
  CHECK(SelectVideoFrames(path, board, sel).size() == 3);
  CHECK_THROWS_WITH(SelectVideoFrames(dir / "missing.avi", board, sel),
                    Catch::Contains("missing.avi: cannot open the video"));
}

TEST_CASE("board YAML round trip and errors name the key") {
  BoardOptions b;
  b.type = BoardType::kCharuco;
  b.cols = 8;
  b.rows = 6;
  b.square_m = 0.04;
  b.marker_m = 0.03;
  const auto dir = testing::MakeTempDir("board_yaml");
  { std::ofstream(dir / "b.yaml") << FormatBoardYaml(b); }
  const BoardOptions r = ReadBoardYaml(dir / "b.yaml");
  CHECK(r.type == BoardType::kCharuco);
  CHECK(r.cols == 8);
  CHECK(r.rows == 6);
  CHECK(r.square_m == Approx(0.04));
  CHECK(r.marker_m == Approx(0.03));
  { std::ofstream(dir / "bad.yaml") << "board: {cols: 5, sqare_m: 0.1}\n"; }
  CHECK_THROWS_WITH(ReadBoardYaml(dir / "bad.yaml"), Catch::Contains("board.sqare_m"));
}

// Real data: the Pose2Sim demo's intrinsics images against its Qualisys calibration.
TEST_CASE("intrinsics of the Pose2Sim demo cameras agree with the Qualisys reference") {
  const auto root = STAGECAP_REQUIRE_SHARED_DATA("real/pose2sim_single/calibration");
  if (root.empty()) return;
  const std::vector<Camera> ref = ReadCalibrationToml(root / "Calib_qualisys.toml");
  BoardOptions board;
  board.cols = 4;
  board.rows = 7;
  board.square_m = 0.06;
  for (int c = 0; c < 4; ++c) {
    const auto files = ListImages(root / fmt::format("intrinsics/int_cam{:02d}_img", c + 1));
    const auto views = DetectBoardInImages(files, board);
    const IntrinsicsResult r = CalibrateIntrinsics(ref[c].name, views, board, {});
    const Camera& q = ref[c];
    // The reference intrinsics held fixed explain these images worse than ours.
    const double ref_rms = EvaluateIntrinsics(q, views, board);
    INFO(FormatIntrinsicsReport(r) << "reference intrinsics on these views: rms " << ref_rms);
    CHECK(r.rms_px < 0.5);
    CHECK(std::abs(r.camera.fx / q.fx - 1) < 0.02);
    CHECK(std::abs(r.camera.fy / q.fy - 1) < 0.02);
    // The principal point differs from Qualisys' by 15-50 px (1-10 %), see
    // docs/calibration.md: ours is consistent across the four cameras and
    // fits the images better than the reference does.
    CHECK(std::abs(r.camera.cx / q.cx - 1) < 0.12);
    CHECK(std::abs(r.camera.cy / q.cy - 1) < 0.04);
    CHECK(r.rms_px < ref_rms);
    std::cout << fmt::format(
        "{}: fx {:.1f} ({:+.2f} %) fy {:.1f} ({:+.2f} %) cx {:.1f} ({:+.2f} %) cy {:.1f} "
        "({:+.2f} %) rms {:.3f} px; reference intrinsics rms {:.3f} px\n",
        q.name, r.camera.fx, 100 * (r.camera.fx / q.fx - 1), r.camera.fy,
        100 * (r.camera.fy / q.fy - 1), r.camera.cx, 100 * (r.camera.cx / q.cx - 1), r.camera.cy,
        100 * (r.camera.cy / q.cy - 1), r.rms_px, ref_rms);
  }
}

TEST_CASE("intrinsics of OpenCV's stereo sample set (9x6 chessboard)") {
  const auto root = STAGECAP_REQUIRE_SHARED_DATA("calibration/opencv_stereo_chessboard_9x6");
  if (root.empty()) return;
  BoardOptions board;    // 9x6 inner corners
  board.square_m = 1.0;  // the sample's unit square
  std::vector<Camera> cams;
  for (const std::string side : {"left", "right"}) {
    std::vector<std::filesystem::path> files;
    for (const auto& f : ListImages(root)) {
      if (f.filename().string().rfind(side, 0) == 0) files.push_back(f);
    }
    REQUIRE(files.size() == 13);
    const IntrinsicsResult r =
        CalibrateIntrinsics(side, DetectBoardInImages(files, board), board, {});
    INFO(FormatIntrinsicsReport(r));
    std::cout << FormatIntrinsicsReport(r);
    CHECK(r.used_views >= 11);
    CHECK(r.rms_px < 0.5);
    CHECK(r.camera.fx > 500);
    CHECK(r.camera.fx < 560);
    CHECK(std::abs(r.camera.cx - 320) < 30);
    CHECK(std::abs(r.camera.cy - 240) < 30);
    cams.push_back(r.camera);
  }
  // The two cameras are the same model: focal lengths agree within 2 %.
  CHECK(std::abs(cams[0].fx / cams[1].fx - 1) < 0.02);

  // Stereo extrinsics from the same pairs (board method): the right camera
  // sits about 3.3 squares to the left camera's right (x), nearly parallel.
  std::vector<std::vector<BoardDetection>> det(2);
  for (int c = 0; c < 2; ++c) {
    for (const auto& f : ListImages(root)) {
      if (f.filename().string().rfind(c == 0 ? "left" : "right", 0) != 0) continue;
      det[c].push_back(DetectBoard(cv::imread(f.string(), cv::IMREAD_GRAYSCALE), board));
    }
  }
  const BoardExtrinsicsResult ext = ExtrinsicsFromBoard(cams, det, board, {});
  const Rigid3d right_from_left =
      ext.cameras[1].cam_from_world * ext.cameras[0].cam_from_world.Inverse();
  std::cout << fmt::format(
      "stereo: right_from_left t = ({:.4f}, {:.4f}, {:.4f}) squares, BA rms {:.3f} px\n",
      right_from_left.translation.x(), right_from_left.translation.y(),
      right_from_left.translation.z(), ext.ba.final_rms_px);
  CHECK(ext.ba.final_rms_px < 0.4);
  CHECK(right_from_left.translation.x() == Approx(-3.33).margin(0.1));
  CHECK(std::abs(right_from_left.translation.y()) < 0.15);
  CHECK(std::abs(right_from_left.translation.z()) < 0.15);
  CHECK(Eigen::AngleAxisd(right_from_left.rotation).angle() < 2.0 * M_PI / 180);
}

}  // namespace stagecap
