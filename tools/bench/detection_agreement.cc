// detection_agreement: BlazePose (ours) against the OpenPose keypoints that
// ship with the Pose2Sim demo, per canonical joint, over every camera.
//
//   build/bin/detection_agreement [--data DIR] [--model lite|full|heavy]
//       [--frames 100] [--out DIR] [--overlay-every 25]
//
// DIR (default ../shared/data/real/pose2sim_single) holds videos/camNN.mp4 and
// openpose_2d_associated/camNN_json/ (BODY_25B, one person). Distances are in
// pixels and as a fraction of the OpenPose torso length (mid-shoulder to
// mid-hip) of the same frame and view. Overlays: OpenPose green, ours red
// (left joints filled, right hollow), our ROI blue.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "detection/blazepose.h"
#include "detection/file_detector.h"
#include "detection/overlay.h"
#include "io/openpose.h"

using namespace stagecap;

namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"BlazePose vs OpenPose agreement on the Pose2Sim demo footage"};
  std::string data = "../shared/data/real/pose2sim_single";
  std::string model = "full", out = "detection_agreement";
  int frames = 100, overlay_every = 25;
  app.add_option("--data", data, "Pose2Sim demo folder")->capture_default_str();
  app.add_option("--model", model, "lite|full|heavy")->capture_default_str();
  app.add_option("--frames", frames, "frames per camera")->capture_default_str();
  app.add_option("--out", out, "folder for overlay PNGs")->capture_default_str();
  app.add_option("--overlay-every", overlay_every, "overlay every K frames (0: none)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  try {
    BlazePoseDetector detector(BlazePoseOptionsFor(ParseBlazePoseModel(model)));
    std::filesystem::create_directories(out);
    // [joint] -> distances (px, fraction of torso), all cameras; and per camera.
    std::vector<std::vector<double>> px(kNumCanonicalJoints), rel(kNumCanonicalJoints);
    std::vector<std::vector<double>> cam_rel;
    // [camera][joint] -> fraction of torso; torso lengths in px.
    std::vector<std::vector<std::vector<double>>> cam_joint_rel;
    std::vector<double> torso_px;
    std::vector<std::string> cam_names;
    int compared = 0, missed = 0;
    for (int cam = 1;; ++cam) {
      const std::string name = fmt::format("cam{:02d}", cam);
      const auto video_path = std::filesystem::path(data) / "videos" / (name + ".mp4");
      const auto json_dir =
          std::filesystem::path(data) / "openpose_2d_associated" / (name + "_json");
      if (!std::filesystem::exists(video_path)) break;
      const OpenPoseSequence openpose = ReadOpenPoseDirectory(json_dir);
      cv::VideoCapture video(video_path.string());
      if (!video.isOpened()) throw std::runtime_error("cannot open " + video_path.string());
      ViewTracker view(detector);
      std::vector<double> this_cam;
      std::vector<std::vector<double>> this_cam_joint(kNumCanonicalJoints);
      cv::Mat image;
      for (int f = 0; f < frames && f < static_cast<int>(openpose.frames.size()); ++f) {
        if (!video.read(image)) break;
        const JointDetection d = view.Detect({cam - 1, f, image, std::nullopt});
        if (openpose.frames[f].empty()) continue;
        const auto op =
            CanonicalFromOpenPose(openpose.frames[f][0].keypoints, KeypointLayout::kBody25B);
        const auto& neck = op[static_cast<int>(CanonicalJoint::kNeck)];
        const auto& pelvis = op[static_cast<int>(CanonicalJoint::kPelvis)];
        if (neck.confidence <= 0 || pelvis.confidence <= 0) continue;
        const double torso = (neck.uv_px - pelvis.uv_px).norm();
        torso_px.push_back(torso);
        ++compared;
        if (!d.person_found) {
          ++missed;
          continue;
        }
        for (int j = 0; j < kNumCanonicalJoints; ++j) {
          if (op[j].confidence <= 0 || d.joints[j].confidence <= 0) continue;
          const double e = (d.joints[j].uv_px - op[j].uv_px).norm();
          px[j].push_back(e);
          rel[j].push_back(e / torso);
          this_cam.push_back(e / torso);
          this_cam_joint[j].push_back(e / torso);
        }
        if (overlay_every > 0 && f % overlay_every == 0) {
          cv::Mat overlay = image.clone();
          DrawJoints(overlay, op, cv::Scalar(0, 200, 0), 5);
          if (detector.last_roi()) DrawRoi(overlay, *detector.last_roi(), cv::Scalar(255, 160, 0));
          DrawJoints(overlay, d.joints, cv::Scalar(0, 0, 255), 5);
          cv::imwrite((std::filesystem::path(out) / fmt::format("{}_{:04d}.png", name, f)).string(),
                      overlay);
        }
      }
      cam_rel.push_back(this_cam);
      cam_joint_rel.push_back(this_cam_joint);
      cam_names.push_back(name);
      std::fprintf(stderr, "%s: %zu comparisons\n", name.c_str(), this_cam.size());
    }
    fmt::print(
        "BlazePose {} vs OpenPose BODY_25B, {} cameras, {} view-frames compared ({} with "
        "no BlazePose person)\n",
        model, cam_names.size(), compared, missed);
    fmt::print("{:<11} {:>6} {:>10} {:>12} {:>10}\n", "joint", "n", "median px", "median/torso",
               "p90/torso");
    std::vector<double> all_px, all_rel;
    for (int j = 0; j < kNumCanonicalJoints; ++j) {
      std::vector<double> s = rel[j];
      std::sort(s.begin(), s.end());
      const double p90 = s.empty() ? NAN : s[std::min(s.size() - 1, s.size() * 9 / 10)];
      fmt::print("{:<11} {:>6} {:>10.1f} {:>12.3f} {:>10.3f}\n", kCanonicalJointNames[j],
                 px[j].size(), Median(px[j]), Median(rel[j]), p90);
      all_px.insert(all_px.end(), px[j].begin(), px[j].end());
      all_rel.insert(all_rel.end(), rel[j].begin(), rel[j].end());
    }
    fmt::print("{:<11} {:>6} {:>10.1f} {:>12.3f}\n", "all", all_px.size(), Median(all_px),
               Median(all_rel));
    for (std::size_t c = 0; c < cam_names.size(); ++c) {
      fmt::print("{}: median/torso {:.3f} over {} joints\n", cam_names[c], Median(cam_rel[c]),
                 cam_rel[c].size());
    }
    fmt::print("median torso length (OpenPose mid-shoulder to mid-hip): {:.0f} px\n",
               Median(torso_px));
    fmt::print("median/torso per camera and joint:\n{:<11}", "joint");
    for (const auto& n : cam_names) fmt::print(" {:>6}", n);
    fmt::print("\n");
    for (int j = 0; j < kNumCanonicalJoints; ++j) {
      fmt::print("{:<11}", kCanonicalJointNames[j]);
      for (const auto& c : cam_joint_rel) fmt::print(" {:>6.3f}", Median(c[j]));
      fmt::print("\n");
    }
    fmt::print("overlays: {}\n", out);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "detection_agreement: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
