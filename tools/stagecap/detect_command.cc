// stagecap detect --session DIR --out DIR [--source blazepose|external] [--endpoint E]
//                 [--model lite|full|heavy] [--model-dir DIR]
//                 [--landmark-model FILE --detector-model FILE] [--frames N]
//                 [--detector-every-frame] [--overlay-every K]
//
// Runs the BlazePose detector (or records an external detector's messages,
// --source external) on every view of a session and writes
// OUT/detections/<cam>.jsonl in the session's layout ([u, v, confidence] per
// canonical joint; docs/session_format.md). With gt/joints2d in the session it
// prints the per-joint 2D error against the ground truth. The models are
// loaded and checked before the first frame: a missing, corrupt or wrong-size
// model stops the command at start-up with the file named.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>

#include "detection/blazepose.h"
#include "detection/external_detector.h"
#include "detection/file_detector.h"
#include "detection/overlay.h"
#include "io/session.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {

struct DetectArgs {
  std::string source = "blazepose";
  std::string endpoint = "tcp://*:5557";
  int timeout_ms = 1000;
  std::string session;
  std::string out;
  std::string model = "full";
  std::string model_dir;
  std::string landmark_model;
  std::string detector_model;
  int landmark_input_px = 256;
  int detector_input_px = 224;
  std::int64_t frames = 0;
  bool detector_every_frame = false;
  int overlay_every = 0;
};

double Median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void Run(const DetectArgs& args) {
  // The detector is set up (models loaded and dry-run, or the socket bound)
  // before any output is written; BlazePose even before the session is read,
  // so a bad model is reported first.
  std::unique_ptr<SessionReader> reader;
  std::unique_ptr<JointDetector> detector;
  BlazePoseDetector* blazepose = nullptr;
  if (args.source == "blazepose") {
    BlazePoseOptions options =
        BlazePoseOptionsFor(ParseBlazePoseModel(args.model),
                            args.model_dir.empty() ? DefaultBlazePoseModelDir()
                                                   : std::filesystem::path(args.model_dir));
    if (!args.landmark_model.empty()) options.landmark_model_path = args.landmark_model;
    if (!args.detector_model.empty()) options.detector_model_path = args.detector_model;
    options.landmark_input_px = args.landmark_input_px;
    options.detector_input_px = args.detector_input_px;
    auto b = std::make_unique<BlazePoseDetector>(options);
    blazepose = b.get();
    detector = std::move(b);
    reader = std::make_unique<SessionReader>(args.session);
  } else if (args.source == "external") {
    reader = std::make_unique<SessionReader>(args.session);
    ExternalDetectorOptions options;
    options.endpoint = args.endpoint;
    options.timeout_ms = args.timeout_ms;
    for (const auto& c : reader->cameras()) options.camera_names.push_back(c.name);
    detector = std::make_unique<ExternalDetector>(options);
  } else {
    throw std::invalid_argument("--source: unknown source '" + args.source +
                                "' (blazepose|external)");
  }
  SessionReader& session = *reader;
  const auto& cameras = session.cameras();

  const std::int64_t n =
      args.frames > 0 ? std::min(args.frames, session.num_frames()) : session.num_frames();
  const std::filesystem::path out = args.out;
  std::filesystem::create_directories(out / "detections");
  if (args.overlay_every > 0) std::filesystem::create_directories(out / "overlays");

  struct Errors {
    std::vector<double> px;
    int visible = 0, detected = 0;
  };
  // Ours, and the session's own detections/ (simulated detections) on the same frames.
  std::vector<Errors> errors(kNumCanonicalJoints), recorded_errors(kNumCanonicalJoints);
  bool have_recorded = false;
  bool have_gt = false;
  double seconds = 0;
  int runs = 0, detector_runs = 0, found = 0;
  std::vector<std::unique_ptr<PoseFileWriter>> writers;
  std::vector<ViewTracker> views;
  std::vector<FileDetector> recorded;
  for (const auto& c : cameras) {
    writers.push_back(std::make_unique<PoseFileWriter>(out / "detections" / (c.name + ".jsonl")));
    views.emplace_back(*detector);
    // A recording of real footage has neither: both comparisons are optional.
    recorded.emplace_back(std::vector<std::vector<PoseFrame>>{
        session.info().has_detections ? session.Detections(static_cast<int>(recorded.size()))
                                      : std::vector<PoseFrame>{}});
  }
  static const std::vector<PoseFrame> kNoGroundTruth;
  const bool need_images = blazepose != nullptr || args.overlay_every > 0;
  // Frame by frame, all views of a frame together (as external senders send them).
  for (std::int64_t f = 0; f < n; ++f) {
    for (std::size_t c = 0; c < cameras.size(); ++c) {
      const int cam = static_cast<int>(c);
      const auto& gt = session.info().has_gt ? session.GroundTruth2d(cam) : kNoGroundTruth;
      ViewTracker& view = views[c];
      const auto& entry = session.index(cam)[f];
      if (entry.status != FrameStatus::kOk) continue;
      cv::Mat image = need_images ? session.ReadFrame(cam, f) : cv::Mat();
      if (args.detector_every_frame) view.Reset();
      const auto t0 = std::chrono::steady_clock::now();
      const JointDetection d = view.Detect({cam, f, image, std::nullopt});
      seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      ++runs;
      detector_runs += d.used_person_detector;
      found += d.person_found;
      writers[c]->Write(ToPoseFrame(d, f, entry.timestamp_ns));
      if (static_cast<std::size_t>(f) < gt.size() && gt[f].frame == f) {
        have_gt = true;
        const JointDetection r = recorded[c].Detect({0, f, {}, {}});
        have_recorded = have_recorded || r.person_found;
        for (int j = 0; j < kNumCanonicalJoints; ++j) {
          auto it = gt[f].joints.find(std::string(kCanonicalJointNames[j]));
          if (it == gt[f].joints.end() || it->second.z() <= 0) continue;
          auto add = [&](const JointDetection& det, Errors& e) {
            ++e.visible;
            if (!det.person_found || det.joints[j].confidence <= 0) return;
            ++e.detected;
            e.px.push_back((det.joints[j].uv_px - it->second.head<2>()).norm());
          };
          add(d, errors[j]);
          add(r, recorded_errors[j]);
        }
      }
      if (args.overlay_every > 0 && f % args.overlay_every == 0) {
        cv::Mat overlay = image.clone();
        if (static_cast<std::size_t>(f) < gt.size() && gt[f].frame == f) {
          DrawJoints(overlay, FromPoseFrame(gt[f]).joints, cv::Scalar(0, 200, 0), 3);
        }
        if (blazepose && blazepose->last_roi()) {
          DrawRoi(overlay, *blazepose->last_roi(), cv::Scalar(255, 160, 0));
        }
        if (d.person_found) DrawJoints(overlay, d.joints, cv::Scalar(0, 0, 255));
        cv::imwrite((out / "overlays" / fmt::format("{}_{:05d}.png", cameras[c].name, f)).string(),
                    overlay);
      }
    }
  }
  fmt::print(
      "detect ({}): {} views x {} frames -> {}/detections; person found in {}/{} ({} person "
      "detector runs); {:.1f} ms per view\n",
      detector->Name(), cameras.size(), n, out.string(), found, runs, detector_runs,
      runs ? 1000 * seconds / runs : 0.0);
  if (!have_gt) return;
  fmt::print("2D error vs gt/joints2d (px) over visible joints{}:\n",
             have_recorded ? "; right: the session's detections/ on the same frames" : "");
  fmt::print("{:<11} {:>8} {:>8} {:>8} {:>9}", "joint", "median", "mean", "p90", "detected");
  if (have_recorded) fmt::print(" | {:>8} {:>8} {:>8} {:>9}", "median", "mean", "p90", "detected");
  fmt::print("\n");
  auto stats = [](const Errors& e) {
    std::vector<double> s = e.px;
    std::sort(s.begin(), s.end());
    double mean = 0;
    for (double v : s) mean += v;
    mean = s.empty() ? NAN : mean / s.size();
    const double p90 = s.empty() ? NAN : s[std::min(s.size() - 1, s.size() * 9 / 10)];
    return fmt::format("{:>8.1f} {:>8.1f} {:>8.1f} {:>8.0f}%", Median(e.px), mean, p90,
                       e.visible ? 100.0 * e.detected / e.visible : 0.0);
  };
  std::vector<double> all, all_recorded;
  for (int j = 0; j < kNumCanonicalJoints; ++j) {
    fmt::print("{:<11} {}", kCanonicalJointNames[j], stats(errors[j]));
    if (have_recorded) fmt::print(" | {}", stats(recorded_errors[j]));
    fmt::print("\n");
    all.insert(all.end(), errors[j].px.begin(), errors[j].px.end());
    all_recorded.insert(all_recorded.end(), recorded_errors[j].px.begin(),
                        recorded_errors[j].px.end());
  }
  fmt::print("{:<11} {:>8.1f}", "all", Median(all));
  if (have_recorded) fmt::print(" {:>29}   {:>8.1f}", "|", Median(all_recorded));
  fmt::print("\n");
}

}  // namespace

void RegisterDetectCommand(CLI::App& app) {
  auto args = std::make_shared<DetectArgs>();
  CLI::App* cmd = app.add_subcommand(
      "detect",
      "Detect 2D joints in every view of a session with BlazePose (ONNX, OpenCV DNN), or record "
      "an external detector's joints sent over ZeroMQ");
  cmd->add_option("--session", args->session, "session directory to read")->required();
  cmd->add_option("--out", args->out, "output directory (gets detections/<cam>.jsonl)")->required();
  cmd->add_option("--source", args->source,
                  "blazepose (in-process) | external (JSON messages over ZeroMQ PUSH -> our "
                  "PULL socket; libs/detection/external_detector.h)")
      ->capture_default_str();
  cmd->add_option("--endpoint", args->endpoint, "--source external: ZeroMQ endpoint to bind")
      ->capture_default_str();
  cmd->add_option("--timeout-ms", args->timeout_ms,
                  "--source external: wait per view and frame before giving up on it")
      ->capture_default_str();
  cmd->add_option("--model", args->model, "BlazePose landmark variant: lite|full|heavy")
      ->capture_default_str();
  cmd->add_option("--model-dir", args->model_dir,
                  "folder of the converted models (default: $STAGECAP_MODEL_DIR or the build "
                  "tree's models/mediapipe_pose)");
  cmd->add_option("--landmark-model", args->landmark_model,
                  "another ONNX landmark model (BlazePose contract, libs/detection/blazepose.h)");
  cmd->add_option("--detector-model", args->detector_model, "another ONNX person detector");
  cmd->add_option("--landmark-input", args->landmark_input_px, "landmark model input side, px")
      ->capture_default_str();
  cmd->add_option("--detector-input", args->detector_input_px, "detector model input side, px")
      ->capture_default_str();
  cmd->add_option("--frames", args->frames, "only the first N frames");
  cmd->add_flag("--detector-every-frame", args->detector_every_frame,
                "run the person detector on every frame instead of tracking the ROI");
  cmd->add_option("--overlay-every", args->overlay_every,
                  "write overlays/<cam>_<frame>.png every K frames (red: detections, green: "
                  "ground truth, blue: ROI)");
  cmd->callback([args] { Run(*args); });
}

}  // namespace stagecap::cli
