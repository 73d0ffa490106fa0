// stagecap calib-check --calib FILE [--points FILE.trc --keypoints DIR]
//
// Without points: a summary of every camera with sanity checks.
// With points and keypoints: the reprojection table of SPEC/issue 2 (3D points
// projected into every camera vs the 2D keypoints of the same frames).
#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>

#include <fmt/format.h>

#include "calibration/reprojection_check.h"
#include "core/calibration_io.h"
#include "core/logging.h"
#include "tools/stagecap/commands.h"
#include "tools/stagecap/keypoint_dirs.h"

namespace stagecap::cli {
namespace {

struct CalibCheckArgs {
  std::string calib;
  std::string points;
  std::string keypoints;
  std::string layout = "body25b";
  std::string size;
  std::string export_path;
  double min_confidence = 0.3;
};

std::optional<Eigen::Vector2i> ParseSize(const std::string& s) {
  if (s.empty()) return std::nullopt;
  int w = 0, h = 0;
  char x = 0;
  std::istringstream is(s);
  if (!(is >> w >> x >> h) || x != 'x' || w <= 0 || h <= 0) {
    throw std::runtime_error(fmt::format("--size '{}': expected WIDTHxHEIGHT, e.g. 1920x1080", s));
  }
  return Eigen::Vector2i(w, h);
}

// Largest normalized radius up to which the radial distortion stays monotonic,
// checked against the image corners.
bool DistortionFoldsInsideImage(const Camera& c) {
  double r_max = 0;
  for (const Eigen::Vector2d& corner :
       {Eigen::Vector2d(0, 0), Eigen::Vector2d(c.width, 0), Eigen::Vector2d(0, c.height),
        Eigen::Vector2d(c.width, c.height)}) {
    r_max = std::max(
        r_max, Eigen::Vector2d((corner.x() - c.cx) / c.fx, (corner.y() - c.cy) / c.fy).norm());
  }
  Eigen::Matrix2d J;
  for (int i = 1; i <= 200; ++i) {
    const double r = r_max * i / 200.0;
    c.Distort({r / std::sqrt(2.0), r / std::sqrt(2.0)}, &J);
    if (J.determinant() <= 0) return true;
  }
  return false;
}

int PrintSummary(const std::vector<Camera>& cams, const std::string& source) {
  fmt::print("{}: {} cameras\n\n", source, cams.size());
  fmt::print("{:<10} {:>11} {:>9} {:>9} {:>8} {:>8} {:>7} {:>7}  {:<26} {:>7}  {}\n", "camera",
             "size", "fx", "fy", "cx", "cy", "hfov", "vfov", "centre_world_m", "dist_m",
             "origin in view");
  int warnings = 0;
  std::vector<std::string> notes;
  for (const Camera& c : cams) {
    const Eigen::Vector3d centre = c.CenterWorld();
    const double hfov = 2 * std::atan(0.5 * c.width / c.fx) * 180 / M_PI;
    const double vfov = 2 * std::atan(0.5 * c.height / c.fy) * 180 / M_PI;
    const auto origin = c.Project(Eigen::Vector3d::Zero());
    fmt::print(
        "{:<10} {:>5}x{:<5} {:>9.2f} {:>9.2f} {:>8.2f} {:>8.2f} {:>6.1f}d {:>6.1f}d  "
        "({:>7.3f},{:>7.3f},{:>7.3f}) {:>7.3f}  {}\n",
        c.name, c.width, c.height, c.fx, c.fy, c.cx, c.cy, hfov, vfov, centre.x(), centre.y(),
        centre.z(), centre.norm(),
        origin ? (c.IsInImage(*origin) ? "yes" : "no (outside image)") : "no (behind)");
    if (std::abs(c.fx / c.fy - 1.0) > 0.05) {
      notes.push_back(
          fmt::format("{}: fx/fy = {:.3f} (pixels far from square)", c.name, c.fx / c.fy));
    }
    if (std::abs(c.cx - 0.5 * c.width) > 0.2 * c.width ||
        std::abs(c.cy - 0.5 * c.height) > 0.2 * c.height) {
      notes.push_back(fmt::format(
          "{}: principal point ({:.1f}, {:.1f}) is far from the image centre", c.name, c.cx, c.cy));
    }
    if (c.model == CameraModel::kOpenCv && DistortionFoldsInsideImage(c)) {
      notes.push_back(
          fmt::format("{}: the distortion model folds over inside the image "
                      "(not invertible near the corners)",
                      c.name));
    }
  }
  for (size_t i = 0; i < cams.size(); ++i) {
    for (size_t j = i + 1; j < cams.size(); ++j) {
      if ((cams[i].CenterWorld() - cams[j].CenterWorld()).norm() < 1e-3) {
        notes.push_back(fmt::format("{} and {} share the same centre", cams[i].name, cams[j].name));
      }
    }
  }
  fmt::print("\n");
  for (const auto& n : notes) {
    fmt::print("warning: {}\n", n);
    ++warnings;
  }
  if (warnings == 0) fmt::print("no warnings\n");
  return warnings;
}

void PrintStats(const std::string& title, const std::vector<ReprojectionStats>& stats) {
  fmt::print("{:<12} {:>7} {:>10} {:>9} {:>8}\n", title, "pairs", "median_px", "mean_px", "p90_px");
  for (const auto& s : stats) {
    fmt::print("{:<12} {:>7} {:>10.2f} {:>9.2f} {:>8.2f}\n", s.name, s.count, s.median_px,
               s.mean_px, s.p90_px);
  }
}

void Run(const CalibCheckArgs& args) {
  const std::vector<Camera> cams = ReadCalibration(args.calib, ParseSize(args.size));
  PrintSummary(cams, args.calib);
  if (!args.export_path.empty()) {
    WriteCalibrationToml(cams, args.export_path);
    fmt::print("wrote {}\n", args.export_path);
  }
  if (args.points.empty()) return;

  const TrcData trc = ReadTrc(args.points);
  const auto dirs = MatchKeypointDirs(cams, args.keypoints);
  std::vector<OpenPoseSequence> keypoints;
  for (const auto& d : dirs) keypoints.push_back(ReadOpenPoseDirectory(d));
  ReprojectionCheckOptions options;
  options.min_confidence = args.min_confidence;
  const auto result =
      RunReprojectionCheck(cams, trc, keypoints, ParseKeypointLayout(args.layout), options);

  fmt::print("\nReprojection of {} ({} markers, {} frames) onto {} ({} layout)\n", args.points,
             trc.marker_names.size(), trc.num_frames(), args.keypoints, args.layout);
  for (size_t c = 0; c < cams.size(); ++c) {
    fmt::print("  {} <- {} ({} frames)\n", cams[c].name, dirs[c].filename().string(),
               keypoints[c].frames.size());
  }
  fmt::print("axis alignment (found by reprojection): {}\n", result.alignment);
  fmt::print("  median {:.2f} px; best wrong alignment {:.1f} px\n\n", result.overall_median_px,
             result.runner_up_median_px);
  PrintStats("camera", result.per_camera);
  fmt::print("\n");
  PrintStats("joint", result.per_joint);
  if (!result.unmatched_markers.empty()) {
    fmt::print("\nmarkers without a keypoint of the same name: {}\n",
               fmt::join(result.unmatched_markers, ", "));
  }
}

}  // namespace

void RegisterCalibCheckCommand(CLI::App& app) {
  auto args = std::make_shared<CalibCheckArgs>();
  CLI::App* cmd = app.add_subcommand(
      "calib-check",
      "Summarize a calibration; with --points/--keypoints, measure reprojection errors");
  cmd->add_option("--calib", args->calib, "calibration.toml or OpenCV .yml/.xml")->required();
  auto* points = cmd->add_option("--points", args->points, "3D points of a sequence (.trc)");
  auto* keypoints = cmd->add_option("--keypoints", args->keypoints,
                                    "folder with one OpenPose JSON folder per camera");
  points->needs(keypoints);
  keypoints->needs(points);
  cmd->add_option("--layout", args->layout, "keypoint layout: body25b | body25")
      ->capture_default_str();
  cmd->add_option("--min-confidence", args->min_confidence, "ignore keypoints below")
      ->capture_default_str();
  cmd->add_option("--size", args->size, "image size WxH for OpenCV files that lack it");
  cmd->add_option("--export", args->export_path, "also write the cameras as calibration.toml");
  cmd->callback([args] { Run(*args); });
}

}  // namespace stagecap::cli
