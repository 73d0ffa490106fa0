// stagecap import pose2sim DIR --out SESSION [--scale S] [--codec C] [--frames N]
//
// Turns a Pose2Sim project folder (calibration/*.toml, videos/, OpenPose JSON
// per camera, optionally pose-3d .trc) into a stagecap session: videos
// (rescaled), calibration, the OpenPose keypoints as detections mapped to the
// canonical joints, and Pose2Sim's triangulation (a peer's result, not ground
// truth) as reference/pose2sim.jsonl in the calibration's world frame.
#include <algorithm>
#include <cctype>
#include <filesystem>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "calibration/reprojection_check.h"
#include "core/calibration_io.h"
#include "io/openpose.h"
#include "io/pose_jsonl.h"
#include "io/session.h"
#include "io/trc.h"
#include "segmentation/pose_prior.h"  // ScaleCamera
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {

namespace fs = std::filesystem;

// The digits of a name ("cam_01" and "cam01.mp4" -> "01" -> 1).
int NumberIn(const std::string& name) {
  std::string digits;
  for (char c : name) {
    if (std::isdigit(static_cast<unsigned char>(c))) digits += c;
  }
  return digits.empty() ? -1 : std::stoi(digits);
}

fs::path FindOne(const fs::path& dir, const std::vector<std::string>& extensions,
                 const std::string& what, const std::string& prefer = "") {
  std::vector<fs::path> found;
  if (fs::is_directory(dir)) {
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string ext = e.path().extension().string();
      if (std::find(extensions.begin(), extensions.end(), ext) != extensions.end())
        found.push_back(e.path());
    }
  }
  std::sort(found.begin(), found.end());
  if (found.empty()) throw std::runtime_error(fmt::format("{}: no {} found", dir.string(), what));
  for (const fs::path& p : found) {
    if (!prefer.empty() && p.filename().string().find(prefer) != std::string::npos) return p;
  }
  return found.front();
}

struct ImportArgs {
  std::string dir, out, codec = "mjpg", layout = "body25b";
  double scale = 0.5;
  std::int64_t frames = -1;
};

void ImportPose2Sim(const ImportArgs& a) {
  const fs::path dir(a.dir);
  if (!fs::is_directory(dir)) throw std::runtime_error(a.dir + ": not a directory");
  const fs::path calib_path = FindOne(dir / "calibration", {".toml"}, "calibration .toml", "Calib");
  std::vector<Camera> full = ReadCalibration(calib_path);
  // Videos and keypoint folders, paired with the cameras by number.
  std::vector<fs::path> videos(full.size()), keypoint_dirs(full.size());
  const fs::path kp_root = fs::is_directory(dir / "openpose_2d_associated")
                               ? dir / "openpose_2d_associated"
                               : dir / "pose-associated";
  for (size_t c = 0; c < full.size(); ++c) {
    const int n = NumberIn(full[c].name);
    if (fs::is_directory(dir / "videos")) {
      for (const auto& e : fs::directory_iterator(dir / "videos")) {
        if (e.is_regular_file() && NumberIn(e.path().stem().string()) == n) videos[c] = e.path();
      }
    }
    if (videos[c].empty()) {
      throw std::runtime_error(fmt::format("{}: no video for camera '{}' (number {})",
                                           (dir / "videos").string(), full[c].name, n));
    }
    if (fs::is_directory(kp_root)) {
      for (const auto& e : fs::directory_iterator(kp_root)) {
        if (e.is_directory() && NumberIn(e.path().filename().string()) == n)
          keypoint_dirs[c] = e.path();
      }
    }
  }
  std::vector<cv::VideoCapture> caps(full.size());
  std::int64_t frames = a.frames;
  double fps = 0;
  for (size_t c = 0; c < full.size(); ++c) {
    caps[c].open(videos[c].string(), cv::CAP_FFMPEG);
    if (!caps[c].isOpened()) throw std::runtime_error(videos[c].string() + ": cannot open");
    const int w = static_cast<int>(caps[c].get(cv::CAP_PROP_FRAME_WIDTH));
    const int h = static_cast<int>(caps[c].get(cv::CAP_PROP_FRAME_HEIGHT));
    // Qualisys pads the calibrated size to a multiple of 16 (1088 for 1080
    // px): within 1% the video is taken as the top-left crop, intrinsics
    // unchanged.
    if ((w != full[c].width || h != full[c].height) && std::abs(w - full[c].width) <= 0.01 * w &&
        std::abs(h - full[c].height) <= 0.01 * h) {
      fmt::print(stderr,
                 "warning: {}: {}x{} frames, calibration of '{}' {}x{}: using the frame size\n",
                 videos[c].string(), w, h, full[c].name, full[c].width, full[c].height);
      full[c].width = w;
      full[c].height = h;
    }
    if (w != full[c].width || h != full[c].height) {
      throw std::runtime_error(fmt::format("{}: {}x{} frames, the calibration of '{}' says {}x{}",
                                           videos[c].string(), w, h, full[c].name, full[c].width,
                                           full[c].height));
    }
    const auto n = static_cast<std::int64_t>(caps[c].get(cv::CAP_PROP_FRAME_COUNT));
    frames = frames < 0 ? n : std::min(frames, n);
    fps = caps[c].get(cv::CAP_PROP_FPS);
  }
  std::vector<OpenPoseSequence> keypoints(full.size());
  bool has_detections = true;
  for (size_t c = 0; c < full.size(); ++c) {
    if (keypoint_dirs[c].empty()) {
      has_detections = false;
      continue;
    }
    keypoints[c] = ReadOpenPoseDirectory(keypoint_dirs[c]);
    frames = std::min<std::int64_t>(frames, keypoints[c].frames.size());
  }
  if (frames <= 0) throw std::runtime_error(a.dir + ": no frames to import");
  std::vector<Camera> cameras;
  for (const Camera& c : full) cameras.push_back(ScaleCamera(c, a.scale));

  SessionInfo info;
  info.name = dir.filename().string();
  info.fps = fps > 0 ? fps : 30;
  info.codec = ParseVideoCodec(a.codec);
  info.has_detections = has_detections;
  info.actor = "unknown (real footage)";
  info.provenance["generator"] = "stagecap import pose2sim";
  info.provenance["source"] = fs::absolute(dir).string();
  info.provenance["calibration"] = calib_path.filename().string();
  info.provenance["scale"] = fmt::format("{}", a.scale);
  const KeypointLayout layout = ParseKeypointLayout(a.layout);
  const std::vector<std::string>& names = KeypointNames(layout);
  {
    SessionWriter writer(a.out, info, cameras);
    cv::Mat frame, small;
    for (std::int64_t f = 0; f < frames; ++f) {
      for (size_t c = 0; c < full.size(); ++c) {
        const TimestampNs t = FrameTimestampNs(f, info.fps);
        if (!caps[c].read(frame)) {
          writer.WriteFrame(static_cast<int>(c), f, t,
                            cv::Mat::zeros(cameras[c].height, cameras[c].width, CV_8UC3),
                            FrameStatus::kMissing);
        } else {
          cv::resize(frame, small, cv::Size(cameras[c].width, cameras[c].height), 0, 0,
                     cv::INTER_AREA);
          writer.WriteFrame(static_cast<int>(c), f, t, small);
        }
        if (!has_detections) continue;
        PoseFrame det;
        det.frame = f;
        det.timestamp_ns = t;
        const auto& people = keypoints[c].frames[f];
        if (!people.empty()) {  // associated: the person of interest first
          const auto& kp = people.front().keypoints;
          for (size_t k = 0; k < kp.size() && k < names.size(); ++k) {
            const auto j = CanonicalJointFromKeypointName(names[k]);
            if (!j || kp[k].confidence <= 0) continue;
            const double kx = static_cast<double>(cameras[c].width) / full[c].width;
            det.joints[std::string(JointName(*j))] = Eigen::Vector3d(
                (kp[k].uv.x() + 0.5) * kx - 0.5, (kp[k].uv.y() + 0.5) * kx - 0.5, kp[k].confidence);
          }
        }
        writer.WriteDetections(static_cast<int>(c), det);
      }
      fmt::print(stderr, "\rimported frame {}/{}", f + 1, frames);
    }
    writer.Close();
  }
  fmt::print(stderr, "\n");
  // Pose2Sim's own triangulation, aligned to the calibration's world frame.
  fs::path trc_dir = fs::is_directory(dir / "pose2sim_3d") ? dir / "pose2sim_3d" : dir / "pose-3d";
  if (fs::is_directory(trc_dir) && has_detections) {
    fs::path trc_path;
    for (const auto& e : fs::directory_iterator(trc_dir)) {
      const std::string n = e.path().filename().string();
      if (e.path().extension() == ".trc" && n.find("filt") == std::string::npos &&
          (trc_path.empty() || n < trc_path.filename().string()))
        trc_path = e.path();
    }
    if (!trc_path.empty()) {
      const TrcData trc = ReadTrc(trc_path);
      const ReprojectionCheckResult check =
          RunReprojectionCheck(full, trc, keypoints, layout, ReprojectionCheckOptions{});
      fs::create_directories(fs::path(a.out) / "reference");
      PoseFileWriter ref(fs::path(a.out) / "reference/pose2sim.jsonl");
      for (int f = 0; f < trc.num_frames() && f < frames; ++f) {
        PoseFrame p;
        p.frame = f;
        p.timestamp_ns = FrameTimestampNs(f, info.fps);
        for (size_t m = 0; m < trc.marker_names.size(); ++m) {
          const auto j = CanonicalJointFromKeypointName(trc.marker_names[m]);
          if (!j || !trc.positions[f][m]) continue;
          p.joints[std::string(JointName(*j))] = check.world_from_points * *trc.positions[f][m];
        }
        ref.Write(p);
      }
      fmt::print("reference: {} ({} frames, {}, median reprojection {:.1f} px) -> {}\n",
                 trc_path.filename().string(), std::min<std::int64_t>(trc.num_frames(), frames),
                 check.alignment, check.overall_median_px,
                 (fs::path(a.out) / "reference/pose2sim.jsonl").string());
    }
  }
  fmt::print("{} cameras x {} frames ({}x{} after scaling by {}) -> {}\n", cameras.size(), frames,
             cameras[0].width, cameras[0].height, a.scale, a.out);
}

}  // namespace

void RegisterImportCommand(CLI::App& app) {
  CLI::App* imp = app.add_subcommand("import", "Import recordings of other tools as sessions");
  imp->require_subcommand(1);
  auto a = std::make_shared<ImportArgs>();
  CLI::App* p2s = imp->add_subcommand(
      "pose2sim", "A Pose2Sim project folder (calibration, videos, OpenPose JSON, .trc)");
  p2s->add_option("dir", a->dir, "Pose2Sim folder")->required();
  p2s->add_option("--out", a->out, "session directory to write")->required();
  p2s->add_option("--scale", a->scale, "image scale, (0, 1]")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 1.0));
  p2s->add_option("--codec", a->codec, "ffv1 | huffyuv | mjpg (the sources are lossy already)")
      ->capture_default_str();
  p2s->add_option("--layout", a->layout, "OpenPose keypoint layout: body25b | body25")
      ->capture_default_str();
  p2s->add_option("--frames", a->frames, "import at most this many frames");
  p2s->callback([a] { ImportPose2Sim(*a); });
}

}  // namespace stagecap::cli
