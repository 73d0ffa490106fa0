// stagecap track --session DIR --method bt|bt_det|full|triangulate --out poses.jsonl
//                [--init auto|gt] [--frames N] [--weights FILE.csv]
// stagecap eval --session DIR --poses FILE [--json FILE] [--plot pck.png]
// stagecap eval --session DIR --compare A.jsonl B.jsonl ... [--plot pck.png]
// stagecap smooth --dofs FILE --actor FILE --out poses.jsonl [--smoothing FILE.yaml]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "body/actor.h"
#include "core/yaml_map.h"
#include "detection/blazepose.h"
#include "eval/pose_eval.h"
#include "io/pose_jsonl.h"
#include "io/pose_motion.h"
#include "io/session.h"
#include "sim/simulator.h"
#include "tools/stagecap/commands.h"
#include "tracking/detector_offsets.h"
#include "tracking/pose_filter.h"
#include "tracking/skeleton_fit.h"
#include "tracking/tracker.h"
#include "tracking/triangulate.h"

namespace stagecap::cli {
namespace {

namespace fs = std::filesystem;

ViewDetections ToViewDetections(const PoseFrame& p) {
  ViewDetections d;
  for (const auto& [name, v] : p.joints) {
    const auto j = CanonicalJointFromName(name);
    if (!j) continue;
    d.uv[static_cast<int>(*j)] = v.head<2>();
    d.confidence[static_cast<int>(*j)] = std::clamp(v.z(), 0.0, 1.0);
  }
  return d;
}

// Per camera, the detection of each frame (empty where the file has none):
// the session's own detections/, or those of another folder's detections/
// (e.g. written by `stagecap detect`).
std::vector<std::vector<ViewDetections>> SessionDetections(SessionReader& session,
                                                           const std::string& folder = "") {
  const int nc = static_cast<int>(session.cameras().size());
  std::vector<std::vector<ViewDetections>> out(nc,
                                               std::vector<ViewDetections>(session.num_frames()));
  for (int c = 0; c < nc; ++c) {
    std::vector<PoseFrame> frames;
    if (!folder.empty()) {
      frames =
          ReadPoseFile(fs::path(folder) / "detections" / (session.cameras()[c].name + ".jsonl"));
    } else if (session.info().has_detections) {
      frames = session.Detections(c);
    }
    for (const PoseFrame& p : frames) {
      if (p.frame >= 0 && p.frame < session.num_frames()) out[c][p.frame] = ToViewDetections(p);
    }
  }
  return out;
}

struct TrackArgs {
  std::string session, method = "full", out, init = "auto", weights, detections = "session";
  std::string actor, detection_offsets;
  int actor_frames = 30;
  std::string model = "full", model_dir;
  std::int64_t frames = -1;
  int rounds = 2;
  int iterations = TrackerOptions{}.iterations;
  double next_round_min_shift_cm = 100 * TrackerOptions{}.next_round_min_shift_m;
  double sog_weight = -1;  // < 0: TrackerOptions' (colour and label SoG have their own)
  double clamp_softness = TrackerOptions{}.sog.clamp_softness;
  double detection_weight = TrackerOptions{}.detection_weight;
  double prior_sigma_deg = TrackerOptions{}.prior.rotation_sigma_deg;
  double refined_prior_sigma_deg = TrackerOptions{}.refined_prior_sigma_deg;
  double prior_scale = TrackerOptions{}.prior.resolution_scale;
  int prior_samples = TrackerOptions{}.prior.samples;
  bool prior_antithetic = TrackerOptions{}.prior.antithetic;
  double prior_motion_gain = TrackerOptions{}.prior.motion_gain;
  double guided_motion_gain = TrackerOptions{}.guided_motion_gain;
  int guide_iterations = TrackerOptions{}.guide_iterations;
  double prior_smoothing_px = TrackerOptions{}.prior.smoothing_px;
  int working_pixels = TrackerOptions{}.segmenter.working_pixels;
  int cut_levels = TrackerOptions{}.segmenter.graph_cut.coarse_levels;
  int sog_leaf_px = TrackerOptions{}.image_sog.min_size_px;
  int cut_band_px = TrackerOptions{}.segmenter.graph_cut.band_px;
  bool albedo_colors = false;
  bool prediction_prior = false;
  bool no_left_right = false;
  bool no_consensus = false;
  bool no_limb_hypotheses = false;
  int limb_ray_samples = LimbHypothesisOptions{}.ray_samples;
  int limb_refine_iterations = LimbHypothesisOptions{}.refine_iterations;
  double unobserved_velocity_gain = TrackerOptions{}.unobserved_velocity_gain;
  double unobserved_motion_gain = TrackerOptions{}.unobserved_motion_gain;
  double penetration_weight = TrackerOptions{}.self_penetration.weight;
  double consensus_tau_px = TrackerOptions{}.consensus.confirmed_tau_px;
  int consensus_views = TrackerOptions{}.consensus.confirm_min_inliers;
  double consensus_max_error_px = TrackerOptions{}.consensus.confirm_max_error_px;
  int recovery_min_views = TrackerOptions{}.recovery.min_views;
  bool smooth = false;
  std::string smoothing, dofs_out;
};

// Output smoothing settings: the defaults, or those of a YAML file with the
// keys of stagecapd's `smoothing:` section (root_position, torso, ..., feet,
// max_gap_s; `enabled` is ignored).
PoseFilterOptions LoadSmoothing(const std::string& path) {
  PoseFilterOptions o;
  if (path.empty()) return o;
  YamlMap m = YamlMap::Load(path);
  m.Get("enabled", true);
  ReadPoseFilterOptions(m, &o);
  m.Finish();
  return o;
}

// One {"frame", "timestamp_ns", "dofs"} line, the layout of gt/dofs.jsonl.
void WriteDofsLine(std::ostream& out, std::int64_t frame, TimestampNs t_ns,
                   const Eigen::VectorXd& dofs) {
  nlohmann::json j;
  j["frame"] = frame;
  j["timestamp_ns"] = t_ns;
  j["dofs"] = std::vector<double>(dofs.data(), dofs.data() + dofs.size());
  out << j.dump() << "\n";
}

// The canonical joints of a pose as a pose-file line.
PoseFrame PoseOfDofs(const Skeleton& skeleton, std::int64_t frame, TimestampNs t_ns,
                     const Eigen::VectorXd& dofs) {
  PoseFrame p;
  p.frame = frame;
  p.timestamp_ns = t_ns;
  const auto joints = skeleton.CanonicalPositions(skeleton.ForwardKinematics(dofs));
  for (int k = 0; k < kNumCanonicalJoints; ++k)
    p.joints[std::string(JointName(static_cast<CanonicalJoint>(k)))] = joints[k];
  return p;
}

// Writes tracked poses (pose file, optional DOF file), through the output
// filter when there is one: with its one frame of look-ahead, frame f is
// written when f + 1 arrives, and the last at Finish (or a Restart).
class PoseOutput {
 public:
  PoseOutput(const Skeleton& skeleton, const std::string& poses, const std::string& dofs,
             std::optional<PoseFilterOptions> smoothing)
      : skeleton_(skeleton), writer_(poses) {
    if (smoothing) filter_.emplace(skeleton, *smoothing);
    if (!dofs.empty()) {
      dofs_.open(dofs, std::ios::trunc);
      if (!dofs_) throw std::runtime_error(dofs + ": cannot write");
    }
  }
  void Add(std::int64_t frame, TimestampNs t_ns, const Eigen::VectorXd& dofs) {
    if (!filter_) return Write(frame, t_ns, dofs);
    const std::optional<Eigen::VectorXd> out = filter_->Push(dofs, t_ns);
    const auto [f_out, t_out] = filter_->lag_frames() == 0 ? std::pair{frame, t_ns} : held_;
    if (out) Write(f_out, t_out, *out);
    held_ = {frame, t_ns};
  }
  // The track restarts: what the filter holds is written, the past forgotten.
  void Restart() {
    if (!filter_) return;
    if (const auto out = filter_->Flush()) Write(held_.first, held_.second, *out);
  }
  void Finish() { Restart(); }

 private:
  void Write(std::int64_t frame, TimestampNs t_ns, const Eigen::VectorXd& dofs) {
    writer_.Write(PoseOfDofs(skeleton_, frame, t_ns, dofs));
    if (dofs_.is_open()) WriteDofsLine(dofs_, frame, t_ns, dofs);
  }
  const Skeleton& skeleton_;
  PoseFileWriter writer_;
  std::ofstream dofs_;
  std::optional<PoseFilter> filter_;
  std::pair<std::int64_t, TimestampNs> held_{0, 0};  // frame and time of the pose held back
};

// The actor to track: --actor, else the session's actor/actor.yaml, else
// (a person without an actor file) the default actor with bone lengths
// measured from the robustly triangulated detections of the first frames.
Actor TrackingActor(const TrackArgs& a, SessionReader& session,
                    const std::vector<std::vector<ViewDetections>>& detections) {
  if (!a.actor.empty()) return LoadActor(a.actor);
  const fs::path own = fs::path(a.session) / "actor/actor.yaml";
  if (fs::exists(own)) return LoadActor(own);
  const int nc = static_cast<int>(session.cameras().size());
  std::vector<CanonicalTargets> frames;
  for (std::int64_t f = 0; f < std::min<std::int64_t>(a.actor_frames, session.num_frames()); ++f) {
    std::vector<ViewDetections> views(nc);
    for (int c = 0; c < nc; ++c) views[c] = detections[c][f];
    frames.push_back(TriangulatedTargets(TriangulateFrame(session.cameras(), views)));
  }
  BoneLengthReport report;
  DefaultActorOptions o;
  o.skeleton = FitBoneLengthsToTargets(Skeleton::Default(), frames, 3, &report);
  fmt::print(
      "{}: no actor file: default actor with bone lengths from the first {} frames' "
      "triangulated detections:",
      a.session, frames.size());
  for (const auto& seg : report.segments)
    fmt::print(" {} {:.0f}->{:.0f} mm", seg.name, 1000 * seg.rest_m, 1000 * seg.fitted_m);
  fmt::print("\n");
  return BuildDefaultActor(o);
}

void RunTrack(const TrackArgs& a) {
  SessionReader session(a.session);
  const fs::path dir(a.session);
  const int nc = static_cast<int>(session.cameras().size());
  const std::int64_t frames =
      a.frames < 0 ? session.num_frames() : std::min(a.frames, session.num_frames());
  const bool live_blazepose = a.detections == "blazepose";
  const auto detections =
      SessionDetections(session, a.detections == "session" || live_blazepose ? "" : a.detections);
  // In-process BlazePose: one detector per view; the crop follows the
  // previous pose's projection (RoiFromJoints), the person detector runs
  // only without one.
  std::vector<std::unique_ptr<BlazePoseDetector>> detectors;
  if (live_blazepose) {
    const BlazePoseOptions bo = BlazePoseOptionsFor(
        ParseBlazePoseModel(a.model),
        a.model_dir.empty() ? DefaultBlazePoseModelDir() : fs::path(a.model_dir));
    for (int c = 0; c < nc; ++c) detectors.push_back(std::make_unique<BlazePoseDetector>(bo));
  }
  const double fps = session.info().fps;
  const auto t_start = std::chrono::steady_clock::now();
  if (a.method == "triangulate") {
    PoseFileWriter writer(a.out);
    if (!session.info().has_detections)
      throw std::runtime_error(a.session + ": no detections/ to triangulate");
    std::array<JointFilter, kNumCanonicalJoints> filters;
    for (std::int64_t f = 0; f < frames; ++f) {
      std::vector<ViewDetections> views(nc);
      for (int c = 0; c < nc; ++c) views[c] = detections[c][f];
      const auto tri = TriangulateFrame(session.cameras(), views);
      PoseFrame p;
      p.frame = f;
      p.timestamp_ns = FrameTimestampNs(f, fps);
      for (int k = 0; k < kNumCanonicalJoints; ++k) {
        if (!tri[k]) {
          filters[k].Reset();
          continue;
        }
        p.joints[std::string(JointName(static_cast<CanonicalJoint>(k)))] =
            filters[k].Filter(tri[k]->p_world, 1.0 / fps);
      }
      writer.Write(p);
    }
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    fmt::print("triangulate: {} frames in {:.1f} s ({:.1f} fps) -> {}\n", frames, s, frames / s,
               a.out);
    return;
  }
  const Actor actor = TrackingActor(a, session, detections);
  TrackerOptions o;
  o.method = ParseTrackingMethod(a.method);
  o.rounds = a.rounds;
  o.iterations = a.iterations;
  o.next_round_min_shift_m = a.next_round_min_shift_cm / 100;
  if (a.sog_weight >= 0) o.sog_weight = o.label_sog_weight = a.sog_weight;
  o.sog.clamp_softness = a.clamp_softness;
  o.detection_weight = a.detection_weight;
  o.prior.rotation_sigma_deg = a.prior_sigma_deg;
  o.refined_prior_sigma_deg = a.refined_prior_sigma_deg;
  o.prior.resolution_scale = a.prior_scale;
  o.prior.samples = a.prior_samples;
  o.prior.antithetic = a.prior_antithetic;
  o.prior.motion_gain = a.prior_motion_gain;
  o.guided_motion_gain = a.guided_motion_gain;
  o.guide_iterations = a.guide_iterations;
  o.prior.smoothing_px = a.prior_smoothing_px;
  o.segmenter.working_pixels = a.working_pixels;
  o.segmenter.graph_cut.coarse_levels = a.cut_levels;
  o.image_sog.min_size_px = a.sog_leaf_px;
  o.segmenter.graph_cut.band_px = a.cut_band_px;
  o.learn_colors = !a.albedo_colors;
  o.detection_guided_prior = !a.prediction_prior;
  o.left_right.enabled = !a.no_left_right;
  o.consensus.enabled = !a.no_consensus;
  o.limbs.enabled = !a.no_limb_hypotheses;
  o.limbs.ray_samples = a.limb_ray_samples;
  o.limbs.refine_iterations = a.limb_refine_iterations;
  o.unobserved_velocity_gain = a.unobserved_velocity_gain;
  o.unobserved_motion_gain = a.unobserved_motion_gain;
  o.self_penetration.weight = a.penetration_weight;
  o.consensus.confirmed_tau_px = a.consensus_tau_px;
  o.consensus.confirm_min_inliers = a.consensus_views;
  o.consensus.confirm_max_error_px = a.consensus_max_error_px;
  o.recovery.min_views = a.recovery_min_views;
  if (!a.detection_offsets.empty())
    o.detection_offsets_m = LoadDetectorOffsets(a.detection_offsets);
  if (!session.info().has_detections && a.detections == "session" &&
      o.method != TrackingMethod::kBt && a.init == "auto")
    throw std::runtime_error(a.session + ": no detections/ (use --method bt --init gt)");
  PoseTracker tracker(actor, session.cameras(), o);
  if (a.init == "gt") {
    tracker.Initialize(ReadGroundTruthDofs(dir).at(0));
  } else if (a.init != "auto") {
    throw std::runtime_error("--init: expected auto or gt, got '" + a.init + "'");
  }
  std::ofstream weights;
  if (!a.weights.empty()) {
    weights.open(a.weights, std::ios::trunc);
    weights << "frame,camera,w_s,w_d,reliability,prior_iou,actor\n";
  }
  PoseOutput output(actor.skeleton, a.out, a.dofs_out,
                    a.smooth || !a.smoothing.empty()
                        ? std::optional<PoseFilterOptions>(LoadSmoothing(a.smoothing))
                        : std::nullopt);
  double seg = 0, sog = 0, opt = 0, det_ms = 0;
  int recoveries = 0, left_right_swaps = 0;
  std::int64_t confirmed = 0, dropped = 0, limb_resets = 0;
  std::int64_t rounds_run = 0;
  std::optional<Eigen::VectorXd> last_dofs;
  for (std::int64_t f = 0; f < frames; ++f) {
    TrackerInput in;
    std::array<Eigen::Vector3d, kNumCanonicalJoints> last_joints;
    if (live_blazepose && last_dofs) {
      last_joints = actor.skeleton.CanonicalPositions(actor.skeleton.ForwardKinematics(*last_dofs));
    }
    for (int c = 0; c < nc; ++c) {
      in.images.push_back(session.ReadFrame(c, f));
      if (!live_blazepose) {
        in.detections.push_back(detections[c][f]);
        continue;
      }
      const auto t0 = std::chrono::steady_clock::now();
      DetectionRequest req;
      req.camera = c;
      req.frame = f;
      req.image = in.images.back();
      if (last_dofs) req.roi = blazepose::RoiFromWorldJoints(session.cameras()[c], last_joints);
      in.detections.push_back(ToViewDetections(detectors[c]->Detect(req)));
      det_ms +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
    const TrackerResult r = tracker.Track(in);
    recoveries += r.recovered_joints > 0;
    left_right_swaps += r.left_right_swaps;
    confirmed += r.consensus.confirmed;
    dropped += r.consensus.dropped;
    limb_resets += r.limb_resets;
    rounds_run += r.rounds;
    last_dofs = r.dofs;
    seg += r.ms_segmentation;
    sog += r.ms_image_sog;
    opt += r.ms_optimisation;
    if (r.initialised_now) output.Restart();
    output.Add(f, FrameTimestampNs(f, fps), r.dofs);
    if (weights.is_open()) {
      for (int c = 0; c < nc; ++c) {
        weights << fmt::format("{},{},{:.4f},{:.4f},{:.4f},{:.4f},{}\n", f,
                               session.cameras()[c].name, r.w_s[c], r.w_d[c], r.reliability[c],
                               r.quality[c].prior_iou, ActorVisibilityName(r.visibility[c]));
      }
    }
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    fmt::print(stderr, "\r{}: frame {}/{} ({:.1f} fps)", a.method, f + 1, frames, (f + 1) / s);
  }
  output.Finish();
  const double s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  fmt::print(stderr, "\n");
  fmt::print(
      "{}: {} frames in {:.1f} s ({:.2f} fps); per frame: detection {:.1f} ms, segmentation {:.1f} "
      "ms (summed over views), image SoG {:.1f} ms, optimisation {:.1f} ms; {:.2f} rounds; {} "
      "recoveries from the triangulation; {} limbs re-initialised; {} views' detections mirrored "
      "back; view-joint "
      "detections confirmed by other views {}, dropped against them {} -> {}\n",
      a.method, frames, s, frames / s, det_ms / frames, seg / frames, sog / frames, opt / frames,
      static_cast<double>(rounds_run) / std::max<std::int64_t>(1, frames), recoveries, limb_resets,
      left_right_swaps, confirmed, dropped, a.out);
}

// ---- detect-offsets ----

struct OffsetArgs {
  std::string session, detections, out, detector = "blazepose full";
  std::int64_t frames = -1;
};

void RunDetectOffsets(const OffsetArgs& a) {
  SessionReader session(a.session);
  const fs::path dir(a.session);
  const Actor actor = LoadActor(dir / "actor/actor.yaml");
  std::vector<Eigen::VectorXd> dofs = ReadGroundTruthDofs(dir);
  if (a.frames >= 0 && static_cast<std::int64_t>(dofs.size()) > a.frames) dofs.resize(a.frames);
  const auto detections = SessionDetections(session, a.detections);
  DetectorOffsetReport report;
  const DetectorJointOffsets offsets =
      FitDetectorOffsets(actor.skeleton, session.cameras(), dofs, detections, {}, &report);
  fmt::print(
      "{} frames x {} views; median reprojection error of the detections at the true "
      "pose, px\n{:<11} {:>6} {:>8} {:>8}   offset in the joint's frame (mm)\n",
      dofs.size(), session.cameras().size(), "joint", "obs", "before", "after");
  for (const auto& j : report.joints) {
    fmt::print("{:<11} {:>6} {:>8.1f} {:>8.1f}   ({:+.0f} {:+.0f} {:+.0f})\n", j.name,
               j.observations, j.median_before_px, j.median_after_px, 1000 * j.offset_m.x(),
               1000 * j.offset_m.y(), 1000 * j.offset_m.z());
  }
  SaveDetectorOffsets(a.out, offsets, a.detector, a.session + " + " + a.detections);
  fmt::print("wrote {}\n", a.out);
}

// ---- smooth ----

struct SmoothArgs {
  std::string dofs, actor, session, out, smoothing, dofs_out;
};

// The service's output filter on a DOF file written by `track --dofs-out`:
// what stagecapd would have published for that sequence (frames more than
// max_gap_s apart restart the filter, as a restarted track does live).
void RunSmooth(const SmoothArgs& a) {
  if (a.actor.empty() && a.session.empty())
    throw std::runtime_error("smooth: give --actor FILE or --session DIR (its actor/actor.yaml)");
  const Actor actor =
      LoadActor(a.actor.empty() ? fs::path(a.session) / "actor/actor.yaml" : fs::path(a.actor));
  std::ifstream in(a.dofs);
  if (!in) throw std::runtime_error(a.dofs + ": cannot read");
  PoseOutput output(actor.skeleton, a.out, a.dofs_out, LoadSmoothing(a.smoothing));
  std::string line;
  int n = 0;
  for (int line_number = 1; std::getline(in, line); ++line_number) {
    if (line.empty()) continue;
    std::int64_t frame = 0;
    TimestampNs t_ns = 0;
    Eigen::VectorXd dofs;
    try {
      const nlohmann::json j = nlohmann::json::parse(line);
      frame = j.at("frame").get<std::int64_t>();
      t_ns = j.value("timestamp_ns", static_cast<TimestampNs>(0));
      const auto v = j.at("dofs").get<std::vector<double>>();
      dofs = Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
    } catch (const nlohmann::json::exception& e) {
      throw std::runtime_error(fmt::format("{}:{}: {}", a.dofs, line_number, e.what()));
    }
    if (dofs.size() != actor.skeleton.num_dofs())
      throw std::runtime_error(fmt::format("{}:{}: {} DOFs, the actor's skeleton has {}", a.dofs,
                                           line_number, dofs.size(), actor.skeleton.num_dofs()));
    output.Add(frame, t_ns, dofs);
    ++n;
  }
  output.Finish();
  fmt::print("smoothed {} frames -> {}\n", n, a.out);
}

// ---- eval (the scoring is libs/eval's) ----

void PrintMotion(const std::vector<std::string>& files,
                 const std::vector<std::vector<PoseFrame>>& poses,
                 const std::vector<PoseFrame>& reference, const char* reference_name) {
  fmt::print("motion: jitter = mean |acceleration| over joints (mm/frame^2), lag of the wrists "
             "behind the {} (frames)\n{:<28} {:>8} {:>10} {:>8} {:>8}\n",
             reference_name, "file", "jitter", "ref jitter", "lag LW", "lag RW");
  for (size_t m = 0; m < files.size(); ++m) {
    const MotionStats s = Motion(poses[m], reference);
    fmt::print("{:<28} {:>8.2f} {:>10.2f} {:>8.2f} {:>8.2f}\n", fs::path(files[m]).stem().string(),
               s.jitter_mm, s.reference_jitter_mm, s.lag_l_wrist, s.lag_r_wrist);
  }
}

// Against a peer's output (not ground truth), e.g. Pose2Sim's .trc imported
// to reference/pose2sim.jsonl: per joint the median distance over the frames
// both have, and the jitter of each (mean |p(t+1) - 2 p(t) + p(t-1)|, the
// frame-to-frame acceleration, mm/frame^2) next to the reference's own.
void PrintComparisonWithReference(const std::string& reference,
                                  const std::vector<std::string>& files) {
  const std::vector<PoseFrame> ref = ReadPoseFile(reference);
  std::vector<std::vector<PoseFrame>> poses;
  for (const std::string& f : files) poses.push_back(ReadPoseFile(f));
  const ReferenceComparison c = CompareWithReference(ref, poses);
  fmt::print("against {} ({} frames): median distance cm [frames] | jitter mm/frame^2\n", reference,
             ref.size());
  fmt::print("{:<11}", "joint");
  for (const std::string& f : files) fmt::print(" {:>26}", fs::path(f).stem().string());
  fmt::print(" {:>12}\n", "ref jitter");
  for (const ReferenceJoint& j : c.joints) {
    fmt::print("{:<11}", j.joint);
    for (size_t m = 0; m < files.size(); ++m) {
      fmt::print(" {:>26}", j.frames[m] == 0 ? std::string("-")
                                             : fmt::format("{:.1f} [{}] | {:.1f}", j.median_cm[m],
                                                           j.frames[m], j.jitter_mm[m]));
    }
    fmt::print(" {:>12.1f}\n", j.reference_jitter_mm);
  }
  fmt::print("{:<11}", "ALL");
  for (double d : c.all_median_cm)
    fmt::print(" {:>26}", std::isnan(d) ? std::string("-") : fmt::format("{:.1f}", d));
  fmt::print("\n");
  PrintMotion(files, poses, ref, "reference");
}

struct EvalArgs {
  std::string reference;
  std::string session, poses, json, plot, method;
  std::vector<std::string> compare;
  std::int64_t frames = -1;
};

void RunEval(const EvalArgs& a) {
  if (!a.reference.empty()) {
    std::vector<std::string> files = a.compare;
    if (!a.poses.empty()) files.insert(files.begin(), a.poses);
    if (files.empty()) throw std::runtime_error("eval: give --poses FILE or --compare FILE...");
    PrintComparisonWithReference(a.reference, files);
    return;
  }
  SessionReader session(a.session);
  std::vector<PoseFrame> gt = session.GroundTruth3d();
  if (a.frames >= 0 && static_cast<std::int64_t>(gt.size()) > a.frames) gt.resize(a.frames);
  if (gt.empty()) throw std::runtime_error(a.session + ": no gt/joints3d.jsonl to compare with");
  std::vector<std::string> files = a.compare;
  if (!a.poses.empty()) files.insert(files.begin(), a.poses);
  if (files.empty()) throw std::runtime_error("eval: give --poses FILE or --compare FILE...");
  const EvalOptions eval_options;
  std::vector<std::pair<std::string, EvalTable>> methods;
  std::vector<std::vector<PoseFrame>> poses;
  for (const std::string& f : files) {
    poses.push_back(ReadPoseFile(f));
    methods.emplace_back(fs::path(f).stem().string(), Evaluate(gt, poses.back(), eval_options));
  }
  fmt::print("{} frames of ground truth; mean +- std (cm), PCK AUC (0..100 cm); missing = 100 cm\n",
             gt.size());
  fmt::print("{:<6}", "joint");
  for (const auto& m : methods) fmt::print(" {:>24}", m.first);
  fmt::print("\n");
  for (size_t j = 0; j < methods[0].second.size(); ++j) {
    fmt::print("{:<6}", methods[0].second[j].first);
    for (const auto& m : methods) {
      const JointStats& s = m.second[j].second;
      fmt::print(" {:>24}", fmt::format("{:.2f} +- {:.2f} ({:.3f}){}", s.mean_cm, s.std_cm, s.auc,
                                        s.missing ? fmt::format(" m{}", s.missing) : ""));
    }
    fmt::print("\n");
  }
  fmt::print(
      "longest run of frames with the joint (ALL: any joint) more than {:.0f} cm off or "
      "missing\n",
      eval_options.off_threshold_cm);
  for (size_t j = 0; j < methods[0].second.size(); ++j) {
    fmt::print("{:<6}", methods[0].second[j].first);
    for (const auto& m : methods) fmt::print(" {:>24}", m.second[j].second.longest_off_frames);
    fmt::print("\n");
  }
  PrintMotion(files, poses, gt, "ground truth");
  if (!a.json.empty()) {
    const nlohmann::json report =
        EvalReport(a.method.empty() ? methods[0].first : a.method, static_cast<int>(gt.size()),
                   methods[0].second, Motion(poses[0], gt), eval_options);
    std::ofstream(a.json) << report.dump(2) << "\n";
    fmt::print("wrote {}\n", a.json);
  }
  if (!a.plot.empty()) {
    PlotPck(methods, a.plot);
    fmt::print("wrote {}\n", a.plot);
  }
}

}  // namespace

void RegisterTrackCommands(CLI::App& app) {
  auto t = std::make_shared<TrackArgs>();
  CLI::App* track = app.add_subcommand("track", "Track the actor through a session");
  track->add_option("--session", t->session, "session directory")->required();
  track->add_option("--method", t->method, "bt | bt_det | full | triangulate")
      ->capture_default_str();
  track->add_option("--out", t->out, "pose file to write (SPEC.md JSONL)")->required();
  track->add_option("--init", t->init, "auto (from the detections) | gt (gt/dofs.jsonl)")
      ->capture_default_str();
  track->add_option("--frames", t->frames, "track the first N frames");
  track->add_option("--actor", t->actor,
                    "actor file (default: the session's actor/actor.yaml; without one, the "
                    "default actor with bone lengths from the triangulated detections)");
  track
      ->add_option("--actor-frames", t->actor_frames,
                   "frames whose triangulated detections measure the bone lengths")
      ->capture_default_str();
  track->add_option("--rounds", t->rounds, "segment-fit rounds per frame (full)")
      ->capture_default_str();
  track
      ->add_option("--next-round-shift", t->next_round_min_shift_cm,
                   "run rounds 2.. only when the previous fit moved a joint by at least this "
                   "many cm from its prior's pose (0 = always; full)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track->add_flag("--albedo-colors", t->albedo_colors,
                  "bt, bt_det: keep the actor file's albedo as the model colours instead of "
                  "taking them from the first frame's images");
  track
      ->add_option("--recovery-min-views", t->recovery_min_views,
                   "views a joint's robust triangulation needs before a disagreement with the "
                   "fit counts towards a recovery")
      ->capture_default_str()
      ->check(CLI::Range(2, 64));
  track
      ->add_option("--unobserved-velocity-gain", t->unobserved_velocity_gain,
                   "share of its velocity a limb's prediction keeps when fewer than 2 views "
                   "detect it (1 = constant velocity)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  track
      ->add_option("--penetration-weight", t->penetration_weight,
                   "weight of the self-penetration term (limbs' SoG balls overlapping their "
                   "sibling's or the torso's; 0 = off)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--unobserved-motion-gain", t->unobserved_motion_gain,
                   "segmentation prior: the motion gain of a limb fewer than 2 views detect, in "
                   "frames fitted to detections (0 = --guided-motion-gain)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track->add_flag("--no-limb-hypotheses", t->no_limb_hypotheses,
                  "keep each frame's fit (default: a limb far from its joints' robust "
                  "triangulation is re-fitted to them and kept where the full energy is lower)");
  track
      ->add_option("--limb-ray-samples", t->limb_ray_samples,
                   "hypotheses along the ray of a wrist or ankle that only one view detects, "
                   "scored by the full energy (0 = none)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--limb-refine-iterations", t->limb_refine_iterations,
                   "fit iterations a limb hypothesis gets before it is compared with the frame's "
                   "fit (0 = compared as inverse kinematics left it)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track->add_flag("--no-consensus", t->no_consensus,
                  "use each detection as given (default: detections that the frame's robust "
                  "triangulation confirms in other views pull with a wider kernel, those that "
                  "contradict it in at least 3 views are dropped)");
  track
      ->add_option("--consensus-tau", t->consensus_tau_px,
                   "Geman-McClure scale of a detection other views confirm (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  track
      ->add_option("--consensus-max-error", t->consensus_max_error_px,
                   "confirm only when the agreeing views' mean reprojection error is at most "
                   "this (px)")
      ->check(CLI::PositiveNumber);
  track
      ->add_option("--consensus-views", t->consensus_views,
                   "views whose detections must agree on a joint to confirm them")
      ->capture_default_str()
      ->check(CLI::Range(2, 64));
  track->add_flag("--no-left-right", t->no_left_right,
                  "feed each view's detections as given (default: a view whose left and right "
                  "limbs are clearly swapped against the prediction is swapped back)");
  track->add_flag("--prediction-prior", t->prediction_prior,
                  "full: centre the first segmentation prior on the extrapolated pose, not on "
                  "the prediction fitted to the frame's detections");
  track
      ->add_option("--sog-weight", t->sog_weight,
                   fmt::format("global weight of the SoG term (default: {} for full's label SoG, "
                               "{} for bt and bt_det's colour SoG)",
                               TrackerOptions{}.label_sog_weight, TrackerOptions{}.sog_weight))
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--clamp-softness", t->clamp_softness,
                   "softness of the label SoG's clamps, as a share of each Gaussian's "
                   "self-overlap (0 = hard)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--detection-weight", t->detection_weight,
                   "global weight of the detection term (bt_det, full)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--prior-sigma", t->prior_sigma_deg,
                   "segmentation prior, round 1: per-DOF std of the pose samples around the "
                   "prediction, degrees (grown with the motion) (full)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--refined-prior-sigma", t->refined_prior_sigma_deg,
                   "segmentation prior, rounds 2..: std around the refined pose, degrees (full)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  track
      ->add_option("--prior-samples", t->prior_samples,
                   "segmentation prior: poses drawn for its label maps")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  track
      ->add_option("--sog-leaf", t->sog_leaf_px,
                   "smallest leaf of the image SoG's quad-tree (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  track
      ->add_option("--cut-levels", t->cut_levels,
                   "segmentation: coarse levels of the graph cut (0 = every pixel at full "
                   "resolution)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--cut-band", t->cut_band_px,
                   "segmentation: half-width of the graph cut's full-resolution band around "
                   "the coarse boundaries (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  track
      ->add_option("--prior-antithetic", t->prior_antithetic,
                   "segmentation prior: its poses in mirrored pairs about the predicted pose "
                   "(true/false)")
      ->capture_default_str();
  track
      ->add_option("--prior-motion-gain", t->prior_motion_gain,
                   "segmentation prior: per-DOF spread added per unit of the predicted per-frame "
                   "change (full; frames whose prediction is not fitted to detections)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--guide-iterations", t->guide_iterations,
                   "L-BFGS iterations of the detection-guided fit before the first segmentation "
                   "(0 = --iterations; full)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--guided-motion-gain", t->guided_motion_gain,
                   "segmentation prior: the same in frames whose prediction is fitted to "
                   "detections in at least 2 views (full)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--prior-smoothing", t->prior_smoothing_px,
                   "segmentation prior: Gaussian smoothing of its shares, sigma in pixels of its "
                   "reduced label maps (full)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track
      ->add_option("--prior-scale", t->prior_scale,
                   "segmentation prior: resolution of its label maps, fraction of the image's (at "
                   "most 160 x 120 pixels; full)")
      ->check(CLI::Range(0.05, 1.0))
      ->capture_default_str();
  track
      ->add_option("--working-pixels", t->working_pixels,
                   "segmentation: images above this many pixels are segmented at the scale that "
                   "brings them to it (0 = full resolution; full)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  track->add_option("--iterations", t->iterations, "optimiser iterations per fit")
      ->capture_default_str();
  track->add_option("--weights", t->weights, "CSV of the per-view adaptive weights");
  track
      ->add_option("--detections", t->detections,
                   "2D detections: session (the session's detections/), blazepose (run "
                   "in-process, crops from the previous pose) or a folder with detections/ "
                   "(e.g. from `stagecap detect`)")
      ->capture_default_str();
  track->add_option(
      "--detection-offsets", t->detection_offsets,
      "where the detector's points sit relative to our joints (YAML from "
      "`stagecap detect-offsets`, e.g. config/detection/blazepose_full_offsets.yaml)");
  track->add_option("--model", t->model, "BlazePose model: lite | full | heavy")
      ->capture_default_str();
  track->add_option("--model-dir", t->model_dir, "folder of the converted BlazePose models");
  track->add_flag("--smooth", t->smooth,
                  "smooth the output as stagecapd does (its default settings; off by default "
                  "here so that evaluations score the tracker itself)");
  track->add_option("--smoothing", t->smoothing,
                    "smooth with the settings of this YAML (the keys of stagecapd's smoothing: "
                    "section); implies --smooth");
  track->add_option("--dofs-out", t->dofs_out,
                    "also write the DOFs of every frame (the layout of gt/dofs.jsonl; after "
                    "smoothing when smoothing)");
  track->callback([t] { RunTrack(*t); });
  auto sm = std::make_shared<SmoothArgs>();
  CLI::App* smooth = app.add_subcommand(
      "smooth", "Smooth a tracked DOF file (track --dofs-out) with the service's output filter");
  smooth->add_option("--dofs", sm->dofs, "DOF file (track --dofs-out)")->required();
  smooth->add_option("--actor", sm->actor, "the actor it was tracked with");
  smooth->add_option("--session", sm->session, "or the session whose actor/actor.yaml that was");
  smooth->add_option("--out", sm->out, "pose file to write")->required();
  smooth->add_option("--smoothing", sm->smoothing,
                     "settings YAML (stagecapd's smoothing: keys; default: the service's)");
  smooth->add_option("--dofs-out", sm->dofs_out, "also write the smoothed DOFs");
  smooth->callback([sm] { RunSmooth(*sm); });
  auto oa = std::make_shared<OffsetArgs>();
  CLI::App* off = app.add_subcommand(
      "detect-offsets",
      "Fit where a detector's 2D points sit relative to our joints, on a simulated session");
  off->add_option("--session", oa->session, "simulated session (gt/dofs.jsonl, actor/)")
      ->required();
  off->add_option("--detections", oa->detections,
                  "folder with detections/ of that session (e.g. from `stagecap detect`)")
      ->required();
  off->add_option("--out", oa->out, "offsets YAML to write")->required();
  off->add_option("--detector", oa->detector, "name recorded in the file")->capture_default_str();
  off->add_option("--frames", oa->frames, "use the first N frames");
  off->callback([oa] { RunDetectOffsets(*oa); });
  auto e = std::make_shared<EvalArgs>();
  CLI::App* ev = app.add_subcommand("eval", "Score pose files against a session's ground truth");
  ev->add_option("--session", e->session, "session directory with gt/joints3d.jsonl")->required();
  ev->add_option("--poses", e->poses, "pose file");
  ev->add_option("--compare", e->compare, "pose files printed side by side")->expected(1, -1);
  ev->add_option("--json", e->json, "report of --poses (SPEC.md layout)");
  ev->add_option("--method", e->method, "method name in the JSON (default: the file name)");
  ev->add_option("--plot", e->plot, "PNG with the PCK curves");
  ev->add_option("--frames", e->frames, "score the first N frames only");
  ev->add_option("--reference", e->reference,
                 "compare with this pose file instead of ground truth (a peer's output, e.g. "
                 "reference/pose2sim.jsonl of an imported Pose2Sim session): median distance "
                 "per joint and jitter");
  ev->callback([e] { RunEval(*e); });
}

}  // namespace stagecap::cli
