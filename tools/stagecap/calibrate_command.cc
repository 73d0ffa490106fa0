// stagecap calibrate: multi-camera calibration (docs/calibration.md).
//
//   calibrate board                        print the board YAML (the defaults or --board FILE)
//   calibrate intrinsics --images DIR ...  one camera per --images / --video
//   calibrate extrinsics --method board|points|person --intrinsics FILE ...
//   calibrate report --calib FILE (--session DIR | --keypoints DIR | --images DIR ...)
//   calibrate compare --calib FILE --truth FILE
//   calibrate simulate-board --calib FILE --out DIR   rendered board views (ground truth)
#include <algorithm>
#include <filesystem>
#include <memory>
#include <random>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "calibration/board.h"
#include "calibration/extrinsics.h"
#include "calibration/intrinsics.h"
#include "calibration/report.h"
#include "core/calibration_io.h"
#include "core/camera_ring.h"
#include "core/joints.h"
#include "io/openpose.h"
#include "io/session.h"
#include "sim/board_render.h"
#include "tools/stagecap/commands.h"
#include "tools/stagecap/keypoint_dirs.h"

namespace stagecap::cli {
namespace {

namespace fs = std::filesystem;

// Creates the folder a file will be written to.
const std::string& ForWriting(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty()) fs::create_directories(parent);
  return path;
}

struct BoardArgs {
  std::string file;
  std::string type = "chessboard";
  int cols = 9, rows = 6;
  double square_m = 0.025, marker_m = 0;
  std::string dictionary = "4x4_50";
};

void AddBoardOptions(CLI::App* app, BoardArgs* b) {
  app->add_option("--board", b->file, "board YAML (see `stagecap calibrate board`)");
  app->add_option("--board-type", b->type, "chessboard | charuco")->capture_default_str();
  app->add_option("--cols", b->cols, "chessboard: inner corners per row; charuco: squares")
      ->capture_default_str();
  app->add_option("--rows", b->rows, "chessboard: inner corners per column; charuco: squares")
      ->capture_default_str();
  app->add_option("--square", b->square_m, "square side, metres")->capture_default_str();
  app->add_option("--marker", b->marker_m, "charuco marker side, metres (0 = 0.75 square)");
  app->add_option("--dictionary", b->dictionary, "charuco ArUco dictionary")->capture_default_str();
}

BoardOptions MakeBoard(const BoardArgs& a) {
  BoardOptions b;
  b.type = ParseBoardType(a.type);
  b.cols = a.cols;
  b.rows = a.rows;
  b.square_m = a.square_m;
  b.marker_m = a.marker_m;
  b.dictionary = a.dictionary;
  if (!a.file.empty()) b = ReadBoardYaml(a.file, b);
  if (!b.Check()) throw std::runtime_error(fmt::format("invalid board: {}", b.Describe()));
  return b;
}

std::vector<std::string> CameraNames(const std::vector<std::string>& given, size_t n) {
  std::vector<std::string> names = given;
  if (!names.empty() && names.size() != n) {
    throw std::runtime_error(fmt::format("--names gives {} names for {} cameras", names.size(), n));
  }
  for (size_t i = names.size(); i < n; ++i) names.push_back(fmt::format("cam_{:02d}", i + 1));
  return names;
}

// ------------------------------------------------------------ intrinsics
struct IntrinsicsArgs {
  BoardArgs board;
  std::vector<std::string> images, videos, names;
  std::string out;
  int min_views = 3, max_views = 40, step = 5;
  int radial = 2;
  bool zero_tangential = false, fix_aspect = false, fix_principal_point = false, fisheye = false;
};

void RunIntrinsics(const IntrinsicsArgs& a) {
  const BoardOptions board = MakeBoard(a.board);
  fmt::print("board: {}\n", board.Describe());
  if (a.images.empty() && a.videos.empty()) {
    throw std::runtime_error("calibrate intrinsics: give --images DIR or --video FILE per camera");
  }
  const auto names = CameraNames(a.names, a.images.size() + a.videos.size());
  IntrinsicsOptions opt;
  opt.min_views = a.min_views;
  opt.radial = a.radial;
  opt.fix_principal_point = a.fix_principal_point;
  opt.fisheye = a.fisheye;
  opt.zero_tangential = a.zero_tangential;
  opt.fix_aspect_ratio = a.fix_aspect;
  std::vector<Camera> cameras;
  size_t k = 0;
  for (const auto& dir : a.images) {
    const auto files = ListImages(dir);
    fmt::print("\n{}: {} images in {}\n", names[k], files.size(), dir);
    const auto views = DetectBoardInImages(files, board);
    const IntrinsicsResult r = CalibrateIntrinsics(names[k++], views, board, opt);
    fmt::print("{}", FormatIntrinsicsReport(r));
    cameras.push_back(r.camera);
  }
  for (const auto& video : a.videos) {
    FrameSelectionOptions sel;
    sel.max_views = a.max_views;
    sel.step = a.step;
    int missing = 0;
    const auto views = SelectVideoFrames(video, board, sel, {}, &missing);
    fmt::print("\n{}: {} frames selected from {} ({} examined frames without the board)\n",
               names[k], views.size(), video, missing);
    const IntrinsicsResult r = CalibrateIntrinsics(names[k++], views, board, opt);
    fmt::print("{}", FormatIntrinsicsReport(r));
    cameras.push_back(r.camera);
  }
  if (!a.out.empty()) {
    WriteCalibrationToml(cameras, ForWriting(a.out));
    fmt::print("\nwrote {} (intrinsics; extrinsics identity until `calibrate extrinsics`)\n",
               a.out);
  }
}

// ------------------------------------------------------------ person input
struct PersonInput {
  PersonDetections detections;
  std::vector<std::vector<KeyedObservation>> keyed;  // for the report
};

PersonInput ReadPersonDetections(const std::vector<Camera>& cameras, const std::string& session,
                                 const std::string& keypoints, const std::string& layout) {
  PersonInput in;
  const size_t n = cameras.size();
  in.detections.per_camera.resize(n);
  in.keyed.resize(n);
  if (!session.empty()) {
    SessionReader reader(session);
    if (reader.cameras().size() != n) {
      throw std::runtime_error(fmt::format("{}: {} cameras, the calibration has {}", session,
                                           reader.cameras().size(), n));
    }
    for (auto name : kCanonicalJointNames) in.detections.joint_names.emplace_back(name);
    for (size_t c = 0; c < n; ++c) {
      for (const PoseFrame& f : reader.Detections(static_cast<int>(c))) {
        for (const auto& [name, v] : f.joints) {
          const auto j = CanonicalJointFromName(name);
          if (!j) continue;
          in.detections.per_camera[c].push_back(
              {static_cast<int>(f.frame), static_cast<int>(*j), v.head<2>(), v.z()});
        }
      }
    }
  } else if (!keypoints.empty()) {
    const KeypointLayout kl = ParseKeypointLayout(layout);
    in.detections.joint_names = KeypointNames(kl);
    const auto dirs = MatchKeypointDirs(cameras, keypoints);
    for (size_t c = 0; c < n; ++c) {
      const OpenPoseSequence seq = ReadOpenPoseDirectory(dirs[c]);
      for (size_t f = 0; f < seq.frames.size(); ++f) {
        // The most confident person of the frame (the associated files hold one).
        const OpenPosePerson* best = nullptr;
        double best_sum = 0;
        for (const auto& p : seq.frames[f]) {
          double sum = 0;
          for (const auto& k : p.keypoints) sum += k.confidence;
          if (sum > best_sum) {
            best_sum = sum;
            best = &p;
          }
        }
        if (best == nullptr) continue;
        for (size_t j = 0; j < best->keypoints.size(); ++j) {
          const Keypoint2d& k = best->keypoints[j];
          if (k.confidence <= 0) continue;
          in.detections.per_camera[c].push_back(
              {static_cast<int>(f), static_cast<int>(j), k.uv, k.confidence});
        }
      }
    }
  } else {
    throw std::runtime_error("give --session DIR or --keypoints DIR");
  }
  return in;
}

void KeyPerson(PersonInput& in, double min_confidence) {
  const std::int64_t nj = static_cast<std::int64_t>(in.detections.joint_names.size());
  for (size_t c = 0; c < in.detections.per_camera.size(); ++c) {
    in.keyed[c].clear();
    for (const auto& d : in.detections.per_camera[c]) {
      if (d.confidence >= min_confidence) in.keyed[c].push_back({d.frame * nj + d.joint, d.uv});
    }
  }
}

// Board views per camera: one images folder per camera, frames paired by sorted order.
std::vector<std::vector<BoardDetection>> DetectBoardFolders(const std::vector<std::string>& dirs,
                                                            const BoardOptions& board) {
  std::vector<std::vector<BoardDetection>> det;
  size_t frames = 0;
  for (const auto& dir : dirs) {
    const auto files = ListImages(dir);
    if (!det.empty() && files.size() != frames) {
      throw CalibrationError(fmt::format("{}: {} images, {} has {} (frames pair by sorted order)",
                                         dir, files.size(), dirs[0], frames));
    }
    frames = files.size();
    std::vector<BoardDetection> d;
    int found = 0;
    for (const auto& v : DetectBoardInImages(files, board)) {
      if (!v.detection.found) {
        fmt::print("  {}/{}: skipped: {}\n", fs::path(dir).filename().string(), v.source,
                   v.detection.reason);
      }
      found += v.detection.found;
      d.push_back(v.detection);
    }
    fmt::print("{}: board in {} of {} images\n", dir, found, files.size());
    det.push_back(std::move(d));
  }
  return det;
}

struct CompareArgs {
  std::string calib, truth;
  bool no_align = false;
  double max_center_cm = 0, max_rotation_deg = 0;  // 0 = no check
};

void PrintComparison(const std::vector<Camera>& est, const std::string& truth_path,
                     const CompareArgs& check = {}) {
  const auto truth = ReadCalibration(truth_path);
  if (truth.size() != est.size()) {
    throw std::runtime_error(
        fmt::format("{}: {} cameras, the estimate has {}", truth_path, truth.size(), est.size()));
  }
  const CalibrationComparison cmp = CompareExtrinsics(est, truth, !check.no_align);
  if (check.no_align) {
    fmt::print("\ncompared with {} in the same world frame (no alignment):\n", truth_path);
  } else {
    fmt::print("\ncompared with {} after a similarity alignment (scale {:.4f}):\n", truth_path,
               cmp.truth_from_estimate.scale);
  }
  fmt::print("camera      centre_error_cm  rotation_error_deg\n");
  for (const auto& e : cmp.cameras) {
    fmt::print("{:<12}{:>15.2f}{:>20.3f}\n", e.name, 100 * e.center_error_m, e.rotation_error_deg);
  }
  fmt::print("max         {:>15.2f}{:>20.3f}\n", 100 * cmp.max_center_error_m,
             cmp.max_rotation_error_deg);
  if (!check.no_align) fmt::print("world up (z) differs by {:.2f} deg\n", cmp.up_error_deg);
  const bool centre_bad =
      check.max_center_cm > 0 && 100 * cmp.max_center_error_m > check.max_center_cm;
  const bool rotation_bad =
      check.max_rotation_deg > 0 && cmp.max_rotation_error_deg > check.max_rotation_deg;
  if (centre_bad || rotation_bad) {
    fmt::print(stderr,
               "calibrate compare: FAILED: errors above --max-center-cm {} / "
               "--max-rotation-deg {}\n",
               check.max_center_cm, check.max_rotation_deg);
    SetExitCode(1);
  } else if (check.max_center_cm > 0 || check.max_rotation_deg > 0) {
    fmt::print("within tolerance\n");
  }
}

// ------------------------------------------------------------ extrinsics
struct ExtrinsicsArgs {
  std::string method;
  std::string intrinsics, out, truth, png;
  BoardArgs board;
  std::vector<std::string> images;
  int reference_frame = -1;
  std::string points;
  std::string session, keypoints, layout = "body25b";
  double height = 0, min_confidence = 0.3;
  std::string baseline, scale_from;
  CompareArgs check;
};

void WriteOutputs(const std::vector<Camera>& cams, const ExtrinsicsArgs& a,
                  const std::vector<std::vector<KeyedObservation>>& keyed) {
  if (!a.out.empty()) {
    WriteCalibrationToml(cams, ForWriting(a.out));
    fmt::print("\nwrote {}\n", a.out);
  }
  if (!keyed.empty()) {
    const CalibrationReport rep = ComputeReprojectionReport(cams, keyed);
    fmt::print("\n{}", FormatReprojectionReport(rep));
    if (!a.png.empty()) {
      cv::imwrite(ForWriting(a.png), DrawCalibrationLayout(cams, rep));
      fmt::print("wrote {}\n", a.png);
    }
  }
  if (!a.truth.empty()) PrintComparison(cams, a.truth, a.check);
}

void RunExtrinsics(const ExtrinsicsArgs& a) {
  std::vector<Camera> cams;
  if (!a.intrinsics.empty()) {
    cams = ReadCalibration(a.intrinsics);
  } else if (!a.session.empty()) {
    cams = ReadCalibrationToml(fs::path(a.session) / "calibration.toml");
  } else {
    throw std::runtime_error("calibrate extrinsics: give --intrinsics FILE");
  }
  fmt::print("{} cameras, intrinsics from {}\n", cams.size(),
             a.intrinsics.empty() ? a.session + "/calibration.toml" : a.intrinsics);
  if (a.method == "board") {
    const BoardOptions board = MakeBoard(a.board);
    fmt::print("board: {}\n", board.Describe());
    if (a.images.size() != cams.size()) {
      throw std::runtime_error(
          fmt::format("--method board: give one --images DIR per camera ({} "
                      "cameras, {} folders)",
                      cams.size(), a.images.size()));
    }
    const auto det = DetectBoardFolders(a.images, board);
    BoardExtrinsicsOptions opt;
    opt.reference_frame = a.reference_frame;
    const BoardExtrinsicsResult r = ExtrinsicsFromBoard(cams, det, board, opt);
    fmt::print("world frame: the board of frame {} (z up)\n", r.reference_frame);
    fmt::print(
        "bundle adjustment: {} cameras, {} board poses, {} corners, rms {:.3f} -> {:.3f} "
        "px, {:.3f} s\n",
        r.ba.cameras, r.ba.points, r.ba.observations, r.ba.initial_rms_px, r.ba.final_rms_px,
        r.ba.seconds);
    std::vector<std::vector<KeyedObservation>> keyed(cams.size());
    for (size_t c = 0; c < cams.size(); ++c) {
      for (size_t f = 0; f < det[c].size(); ++f) {
        for (size_t k = 0; k < det[c][f].ids.size(); ++k) {
          keyed[c].push_back({static_cast<std::int64_t>(f) * board.NumCorners() + det[c][f].ids[k],
                              det[c][f].uv[k]});
        }
      }
    }
    WriteOutputs(r.cameras, a, keyed);
  } else if (a.method == "points") {
    if (a.points.empty()) throw std::runtime_error("--method points needs --points FILE");
    const PointsExtrinsicsResult r = ExtrinsicsFromPoints(cams, ReadScenePoints(a.points));
    for (size_t c = 0; c < cams.size(); ++c) {
      fmt::print("{}: {} points, rms {:.2f} px\n", r.cameras[c].name, r.points_per_camera[c],
                 r.rms_px_per_camera[c]);
    }
    WriteOutputs(r.cameras, a, {});
  } else if (a.method == "person") {
    PersonInput in = ReadPersonDetections(cams, a.session, a.keypoints, a.layout);
    PersonExtrinsicsOptions opt;
    opt.min_confidence = a.min_confidence;
    opt.top_joint_height_m = a.height;
    if (!a.baseline.empty()) {
      // cam_a,cam_b,metres
      const auto c1 = a.baseline.find(','), c2 = a.baseline.rfind(',');
      if (c1 == std::string::npos || c1 == c2) {
        throw std::runtime_error("--baseline: expected CAM_A,CAM_B,METRES");
      }
      const std::string na = a.baseline.substr(0, c1), nb = a.baseline.substr(c1 + 1, c2 - c1 - 1);
      for (size_t c = 0; c < cams.size(); ++c) {
        if (cams[c].name == na) opt.baseline_camera_a = static_cast<int>(c);
        if (cams[c].name == nb) opt.baseline_camera_b = static_cast<int>(c);
      }
      opt.baseline_m = std::stod(a.baseline.substr(c2 + 1));
    }
    PersonExtrinsicsResult r = ExtrinsicsFromPerson(cams, in.detections, opt);
    if (!a.scale_from.empty()) {
      // Metric scale from another calibration of the same cameras (e.g. a
      // board): the median ratio of camera-to-camera distances, applied about
      // the world origin (the floor stays at z = 0).
      const std::vector<Camera> ref = ReadCalibration(a.scale_from);
      std::vector<double> ratios;
      for (size_t i = 0; i < cams.size(); ++i) {
        for (size_t j = i + 1; j < cams.size(); ++j) {
          const Camera *ri = nullptr, *rj = nullptr;
          for (const Camera& c : ref) {
            if (c.name == cams[i].name) ri = &c;
            if (c.name == cams[j].name) rj = &c;
          }
          if (ri == nullptr || rj == nullptr) continue;
          const double d = (r.cameras[i].CenterWorld() - r.cameras[j].CenterWorld()).norm();
          if (d > 0) ratios.push_back((ri->CenterWorld() - rj->CenterWorld()).norm() / d);
        }
      }
      if (ratios.empty()) {
        throw std::runtime_error(fmt::format(
            "--scale-from {}: no two cameras with the same names as ours", a.scale_from));
      }
      std::sort(ratios.begin(), ratios.end());
      Similarity3d sim;
      sim.scale = ratios[ratios.size() / 2];
      TransformCameras(sim, r.cameras);
      fmt::print("scale from {}: x{:.4f} (median over {} camera pairs)\n", a.scale_from, sim.scale,
                 ratios.size());
    }
    for (size_t c = 0; c < cams.size(); ++c) {
      fmt::print("{}: {} observations, rms {:.2f} px\n", r.cameras[c].name,
                 r.observations_per_camera[c], r.rms_px_per_camera[c]);
    }
    KeyPerson(in, a.min_confidence);
    WriteOutputs(r.cameras, a, in.keyed);
  } else {
    throw std::runtime_error(
        fmt::format("--method '{}': expected board, points or person", a.method));
  }
}

// ------------------------------------------------------------ report
struct ReportArgs {
  std::string calib, session, keypoints, layout = "body25b", png, truth;
  BoardArgs board;
  std::vector<std::string> images;
  double min_confidence = 0.3, inlier_px = 20;
};

void RunReport(const ReportArgs& a) {
  const std::vector<Camera> cams = ReadCalibration(a.calib);
  std::vector<std::vector<KeyedObservation>> keyed;
  if (!a.images.empty()) {
    const BoardOptions board = MakeBoard(a.board);
    const auto det = DetectBoardFolders(a.images, board);
    keyed.resize(cams.size());
    for (size_t c = 0; c < cams.size() && c < det.size(); ++c) {
      for (size_t f = 0; f < det[c].size(); ++f) {
        for (size_t k = 0; k < det[c][f].ids.size(); ++k) {
          keyed[c].push_back({static_cast<std::int64_t>(f) * board.NumCorners() + det[c][f].ids[k],
                              det[c][f].uv[k]});
        }
      }
    }
  } else {
    PersonInput in = ReadPersonDetections(cams, a.session, a.keypoints, a.layout);
    KeyPerson(in, a.min_confidence);
    keyed = in.keyed;
  }
  ReprojectionReportOptions ro;
  ro.inlier_px = a.inlier_px;
  const CalibrationReport rep = ComputeReprojectionReport(cams, keyed, ro);
  fmt::print("{}: {} cameras\n{}", a.calib, cams.size(), FormatReprojectionReport(rep));
  if (!a.png.empty()) {
    cv::imwrite(ForWriting(a.png), DrawCalibrationLayout(cams, rep));
    fmt::print("wrote {}\n", a.png);
  }
  if (!a.truth.empty()) PrintComparison(cams, a.truth);
}

// ------------------------------------------------------------ simulate-board
struct SimBoardArgs {
  std::string calib, out;
  int ring_cameras = 4;
  double ring_radius = 3.0, ring_height = 2.6;
  BoardArgs board;
  int frames = 12;
  std::uint64_t seed = 1;
};

void RunSimulateBoard(const SimBoardArgs& a) {
  std::vector<Camera> cams;
  if (!a.calib.empty()) {
    cams = ReadCalibration(a.calib);
  } else {
    CameraRingOptions ro;
    ro.num_cameras = a.ring_cameras;
    ro.radius_m = a.ring_radius;
    ro.height_m = a.ring_height;
    ro.look_at_world = Eigen::Vector3d(0, 0, 0.6);
    ro.distortion = {-0.08, 0.01, 0, 0, 0};
    cams = MakeCameraRing(ro);
  }
  fs::create_directories(a.out);
  WriteCalibrationToml(cams, fs::path(a.out) / "truth.toml");
  const BoardOptions board = MakeBoard(a.board);
  // Frame 0: flat on the floor at the world origin (board z = -world z);
  // then upright poses facing a pair of neighbouring cameras (+-25 deg) at 0.6-1.4 m height.
  std::vector<Rigid3d> poses;
  const Eigen::Matrix3d flip = Eigen::Vector3d(1, -1, -1).asDiagonal();
  const Eigen::Vector3d half(0.5 * (board.CornerCols() - 1) * board.square_m,
                             0.5 * (board.NumCorners() / board.CornerCols() - 1) * board.square_m,
                             0);
  poses.emplace_back(flip, Eigen::Vector3d::Zero());
  std::mt19937_64 rng(a.seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int f = 1; f < a.frames; ++f) {
    // Facing between two neighbouring cameras, so that both see it.
    const size_t k = (f - 1) % cams.size();
    const Eigen::Vector3d target =
        0.5 * (cams[k].CenterWorld() + cams[(k + 1) % cams.size()].CenterWorld());
    // One draw a statement: a call's argument order is unspecified (GCC draws the
    // last first, Clang the first); this is GCC's order, so sessions stay the same.
    const double cz = u(rng), cy = u(rng), cx = u(rng);
    const Eigen::Vector3d c(0.4 * cx, 0.4 * cy, 1.0 + 0.4 * cz);
    // Board z (into the board) points away from the cameras.
    Eigen::Vector3d z = (c - target).normalized();
    const double tilt = u(rng), pan = u(rng);  // GCC's order, as above
    z = (Eigen::AngleAxisd(0.45 * pan, Eigen::Vector3d::UnitZ()) *
         Eigen::AngleAxisd(0.3 * tilt, z.cross(Eigen::Vector3d::UnitZ()).normalized()) * z)
            .normalized();
    // Board y roughly down (world -z), spun by up to +-30 deg about z.
    Eigen::Vector3d y = -Eigen::Vector3d::UnitZ();
    y = (y - y.dot(z) * z).normalized();
    y = Eigen::AngleAxisd(0.5 * u(rng), z) * y;
    Eigen::Matrix3d r;
    r.col(0) = y.cross(z);
    r.col(1) = y;
    r.col(2) = z;
    poses.emplace_back(r, c - r * half);
  }
  for (size_t c = 0; c < cams.size(); ++c) {
    const fs::path dir = fs::path(a.out) / cams[c].name;
    fs::create_directories(dir);
    for (size_t f = 0; f < poses.size(); ++f) {
      BoardRenderOptions ro;
      ro.seed = a.seed * 1000 + c * 100 + f;
      const cv::Mat img = RenderBoard(cams[c], board, poses[f], ro);
      cv::imwrite((dir / fmt::format("frame_{:04d}.png", f)).string(), img);
    }
    fmt::print("{}: {} views in {}\n", cams[c].name, poses.size(), dir.string());
  }
  fmt::print("cameras (ground truth): {}\n", (fs::path(a.out) / "truth.toml").string());
}

}  // namespace

void RegisterCalibrateCommands(CLI::App& app) {
  CLI::App* cal = app.add_subcommand(
      "calibrate", "camera calibration: intrinsics, extrinsics (board, points, person), report");
  cal->require_subcommand(1);

  auto* bd = cal->add_subcommand("board", "print the board YAML (defaults, or --board FILE)");
  auto board_args = std::make_shared<BoardArgs>();
  AddBoardOptions(bd, board_args.get());
  bd->callback([board_args] { fmt::print("{}", FormatBoardYaml(MakeBoard(*board_args))); });

  auto ia = std::make_shared<IntrinsicsArgs>();
  auto* in = cal->add_subcommand("intrinsics", "intrinsics per camera from board images or video");
  AddBoardOptions(in, &ia->board);
  in->add_option("--images", ia->images,
                 "folder of board images of one camera (repeat per camera)");
  in->add_option("--video", ia->videos, "board video of one camera (repeat; frames auto-selected)");
  in->add_option("--names", ia->names, "camera names (default cam_01, cam_02, ...)")
      ->delimiter(',');
  in->add_option("--out", ia->out, "write the intrinsics as calibration.toml");
  in->add_option("--min-views", ia->min_views, "usable views needed")->capture_default_str();
  in->add_option("--max-views", ia->max_views, "video: views kept")->capture_default_str();
  in->add_option("--step", ia->step, "video: examine every step-th frame")->capture_default_str();
  in->add_option("--radial", ia->radial, "radial coefficients estimated (0..3: k1, k2, k3)")
      ->capture_default_str();
  in->add_flag("--fix-principal-point", ia->fix_principal_point, "principal point at the centre");
  in->add_flag("--fisheye", ia->fisheye, "equidistant fisheye model [k1..k4]");
  in->add_flag("--zero-tangential", ia->zero_tangential, "p1 = p2 = 0");
  in->add_flag("--fix-aspect", ia->fix_aspect, "fx = fy");
  in->callback([ia] { RunIntrinsics(*ia); });

  auto ea = std::make_shared<ExtrinsicsArgs>();
  auto* ex = cal->add_subcommand("extrinsics", "camera poses in one world frame (z up, metres)");
  ex->add_option("--method", ea->method, "board | points | person")->required();
  ex->add_option("--intrinsics", ea->intrinsics,
                 "calibration with the intrinsics (default for person: the session's)");
  ex->add_option("--out", ea->out, "write calibration.toml");
  ex->add_option("--png", ea->png, "write the layout and reprojection picture");
  ex->add_option("--truth", ea->truth, "compare with this calibration (similarity-aligned)");
  ex->add_flag("--truth-no-align", ea->check.no_align, "compare without the alignment");
  ex->add_option("--max-center-cm", ea->check.max_center_cm,
                 "with --truth: exit 1 when a centre is off by more");
  ex->add_option("--max-rotation-deg", ea->check.max_rotation_deg,
                 "with --truth: exit 1 when a rotation is off by more");
  AddBoardOptions(ex, &ea->board);
  ex->add_option("--images", ea->images, "board: one image folder per camera, in camera order");
  ex->add_option("--reference-frame", ea->reference_frame,
                 "board: frame whose board is the world (default: seen by most cameras)");
  ex->add_option("--points", ea->points, "points: file of 'point NAME X Y Z' / 'obs CAM NAME U V'");
  ex->add_option("--session", ea->session, "person: session with detections/");
  ex->add_option("--keypoints", ea->keypoints, "person: OpenPose JSON folders, one per camera");
  ex->add_option("--layout", ea->layout, "person: OpenPose layout body25 | body25b")
      ->capture_default_str();
  ex->add_option("--height", ea->height,
                 "person: height of the highest joint above the lowest foot joint when standing "
                 "(metres), sets the scale");
  ex->add_option("--baseline", ea->baseline, "person: CAM_A,CAM_B,METRES known camera distance");
  ex->add_option("--scale-from", ea->scale_from,
                 "person: metric scale from another calibration of these cameras (e.g. a board's)");
  ex->add_option("--min-confidence", ea->min_confidence, "person: detections below are ignored")
      ->capture_default_str();
  ex->callback([ea] { RunExtrinsics(*ea); });

  auto ra = std::make_shared<ReportArgs>();
  auto* rp = cal->add_subcommand("report", "reproject observations and print per-camera errors");
  rp->add_option("--calib", ra->calib, "calibration to check")->required();
  rp->add_option("--session", ra->session, "session with detections/");
  rp->add_option("--keypoints", ra->keypoints, "OpenPose JSON folders, one per camera");
  rp->add_option("--layout", ra->layout, "OpenPose layout")->capture_default_str();
  rp->add_option("--images", ra->images, "board image folders, one per camera");
  AddBoardOptions(rp, &ra->board);
  rp->add_option("--png", ra->png, "write the layout and reprojection picture");
  rp->add_option("--truth", ra->truth, "also compare with this calibration");
  rp->add_option("--min-confidence", ra->min_confidence, "detections below are ignored")
      ->capture_default_str();
  rp->add_option("--inlier-px", ra->inlier_px, "errors above count as outliers")
      ->capture_default_str();
  rp->callback([ra] { RunReport(*ra); });

  auto ca = std::make_shared<CompareArgs>();
  auto* cm = cal->add_subcommand("compare", "camera centre and rotation differences");
  cm->add_option("--calib", ca->calib, "estimated calibration")->required();
  cm->add_option("--truth", ca->truth, "reference calibration")->required();
  cm->add_flag("--no-align", ca->no_align, "compare in the world frames as they are");
  cm->add_option("--max-center-cm", ca->max_center_cm, "exit 1 when a centre is off by more");
  cm->add_option("--max-rotation-deg", ca->max_rotation_deg,
                 "exit 1 when a rotation is off by more");
  cm->callback([ca] { PrintComparison(ReadCalibration(ca->calib), ca->truth, *ca); });

  auto sa = std::make_shared<SimBoardArgs>();
  auto* sb =
      cal->add_subcommand("simulate-board", "render board views from known cameras (ground truth)");
  sb->add_option("--calib", sa->calib, "cameras (default: a ring, see --ring-*)");
  sb->add_option("--ring-cameras", sa->ring_cameras, "ring: cameras")->capture_default_str();
  sb->add_option("--ring-radius", sa->ring_radius, "ring: radius, metres")->capture_default_str();
  sb->add_option("--ring-height", sa->ring_height, "ring: camera height, metres")
      ->capture_default_str();
  sb->add_option("--out", sa->out, "output folder (one image folder per camera)")->required();
  AddBoardOptions(sb, &sa->board);
  sb->add_option("--frames", sa->frames, "board poses (frame 0 flat at the origin)")
      ->capture_default_str();
  sb->add_option("--seed", sa->seed, "random seed")->capture_default_str();
  sb->callback([sa] { RunSimulateBoard(*sa); });
}

}  // namespace stagecap::cli
