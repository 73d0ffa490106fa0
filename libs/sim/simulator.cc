#include "sim/simulator.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <ctime>
#include <fstream>
#include <numeric>
#include <random>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "body/makehuman.h"
#include "body/retarget.h"
#include "core/calibration_io.h"
#include "core/camera_ring.h"
#include "core/logging.h"
#include "core/options.h"
#include "core/yaml_map.h"
#include "tracking/tracker.h"

namespace stagecap {

bool SimulationOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(frames, 0);
  return true;
}

namespace {

// A scheduled detector dropout covers this camera, joint and time.
bool DroppedOut(const ScenarioDetections& det, int camera, const std::string& joint, double t) {
  for (const ScenarioDetections::Dropout& o : det.dropouts) {
    if (t < o.from_s || t >= o.to_s) continue;
    if (!o.cameras.empty() &&
        std::find(o.cameras.begin(), o.cameras.end(), camera) == o.cameras.end())
      continue;
    if (!o.joints.empty() && std::find(o.joints.begin(), o.joints.end(), joint) == o.joints.end())
      continue;
    return true;
  }
  return false;
}

// One RNG stream per (seed, camera, frame, purpose).
std::mt19937_64 Stream(std::uint64_t seed, int camera, std::int64_t frame, int purpose) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(camera + 1), static_cast<std::uint32_t>(frame),
                    static_cast<std::uint32_t>(purpose)};
  return std::mt19937_64(seq);
}

// Linear [0, 1] -> sRGB [0, 255], 4096-entry table.
const std::array<float, 4097>& SrgbTable() {
  static const std::array<float, 4097> table = [] {
    std::array<float, 4097> t{};
    for (int i = 0; i <= 4096; ++i) {
      const double l = i / 4096.0;
      t[i] = static_cast<float>(
          255.0 * (l <= 0.0031308 ? 12.92 * l : 1.055 * std::pow(l, 1 / 2.4) - 0.055));
    }
    return t;
  }();
  return table;
}

int FindRootDof(const Skeleton& s, DofType type,
                const Eigen::Vector3d& axis = Eigen::Vector3d::Zero()) {
  for (int d : s.joint(0).dofs) {
    const Dof& dof = s.dofs()[d];
    if (dof.type != type) continue;
    if (type != DofType::kRotation || std::abs(std::abs(dof.axis.dot(axis)) - 1.0) < 1e-9) return d;
  }
  return -1;
}

}  // namespace

Simulator::Simulator(const Scenario& scenario) : scenario_(scenario) {
  auto log = GetLogger("sim");
  // Actor.
  if (!scenario.actor_makehuman.empty()) {
    MakeHumanOptions o;
    o.colors = scenario.actor_colors;
    actor_ = ImportMakeHuman(scenario.actor_makehuman, o).actor;
  } else if (scenario.actor == "default") {
    DefaultActorOptions o;
    o.colors = scenario.actor_colors;
    actor_ = BuildDefaultActor(o);
  } else {
    actor_ = LoadActor(scenario.actor);
    if (!scenario.actor_colors.empty()) {
      ApplyColorOverrides(scenario.actor_colors, &actor_.materials);
      actor_.GenerateTextures();
    }
  }
  // Cameras.
  const ScenarioCameras& c = scenario.cameras;
  if (!c.calibration.empty()) {
    cameras_ = ReadCalibration(c.calibration);
  } else {
    CameraRingOptions ring;
    ring.num_cameras = c.count;
    ring.radius_m = c.radius_m;
    ring.height_m = c.height_m;
    ring.look_at_world = c.look_at;
    ring.start_angle_deg = c.start_angle_deg;
    ring.width = c.width;
    ring.height = c.height;
    ring.horizontal_fov_deg = c.hfov_deg;
    ring.distortion = c.distortion;
    cameras_ = MakeCameraRing(ring);
  }
  std::mt19937_64 rng(scenario.seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (size_t i = 0; i < cameras_.size(); ++i) {
    const double gain = 1.0 + c.gain_spread * u(rng);
    Eigen::Vector3d wb;
    for (int k = 0; k < 3; ++k) wb(k) = 1.0 + c.white_balance_spread * u(rng);
    camera_gain_rgb_.push_back(c.exposure * gain * wb);
  }
  // Motion: retarget once.
  const BvhClip clip = ReadBvh(scenario.motion.bvh);
  std::string map_name = scenario.motion.joint_map;
  const JointMap map =
      map_name == "auto" ? DetectJointMap(clip, &map_name) : ReadJointMap(map_name);
  RetargetOptions ro;
  ro.translation_scale = scenario.motion.scale;
  RetargetResult r = Retarget(clip, actor_.skeleton, map, ro);
  clip_poses_ = std::move(r.poses);
  clip_frame_time_s_ = r.frame_time_s;
  const double clip_length = clip_frame_time_s_ * (clip_poses_.size() - 1);
  const double needed =
      scenario.motion.start_s + scenario.motion.speed * (scenario.frames - 1) / c.fps;
  if (needed > clip_length) {
    log->warn("{}: the clip lasts {:.2f} s but the scenario needs {:.2f} s; the last pose is held",
              scenario.motion.bvh, clip_length, needed);
  }
  if (scenario.motion.center) {
    // Centre the bounding box of the pelvis path over the session.
    place_offset_.setZero();
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e9), hi = Eigen::Vector2d::Constant(-1e9);
    for (int k = 0; k <= 30; ++k) {
      const double t = (scenario.frames - 1) / c.fps * k / 30.0;
      const Eigen::Vector2d p = actor_.skeleton.ForwardKinematics(PoseAt(t)).world_p[0].head<2>();
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    // PoseAt rotates by yaw after adding the offset: undo the rotation here.
    const Eigen::Vector2d centre =
        0.5 * (lo + hi) - Eigen::Vector2d(scenario.motion.place_x, scenario.motion.place_y);
    place_offset_ = -(Eigen::Rotation2Dd(-scenario.motion.yaw_deg * M_PI / 180) * centre);
  }
  room_ = BuildRoom(scenario.room, scenario.seed);
  for (size_t i = 0; i < scenario.distractors.size(); ++i) {
    auto d = std::make_unique<Distractor>();
    d->spec = scenario.distractors[i];
    if (d->spec.type == "box") {
      d->box.mesh = BoxMesh(d->spec.size_m);
      d->box.textures = {GenerateSurfaceTexture(d->spec.surface, scenario.seed + 17 + i)};
      d->box.texture_tile_m = 1.0;
    } else {
      DefaultActorOptions o;
      o.colors = d->spec.colors;
      d->actor = std::make_unique<Actor>(BuildDefaultActor(o));
      // A bystander without its own clip plays the main one, with its map.
      const bool own_clip = !d->spec.bvh.empty();
      const std::string bvh = own_clip ? d->spec.bvh : scenario.motion.bvh;
      std::string bmap = d->spec.joint_map;
      if (bmap.empty()) bmap = own_clip ? "auto" : scenario.motion.joint_map;
      RetargetResult br;
      try {
        const BvhClip bclip = ReadBvh(bvh);
        br = Retarget(bclip, d->actor->skeleton,
                      bmap == "auto" ? DetectJointMap(bclip) : ReadJointMap(bmap));
      } catch (const std::exception& e) {
        throw std::runtime_error(fmt::format(
            "distractors[{}] (bystander, clip {}{}, joint_map {}): {}", i, bvh,
            own_clip ? "" : " inherited from motion.bvh", bmap, e.what()));
      }
      d->poses = std::move(br.poses);
      d->frame_time_s = br.frame_time_s;
    }
    distractors_.push_back(std::move(d));
  }
  // The room is static: rasterise it once per camera into a G-buffer.
  for (const Camera& cam : cameras_) {
    RenderTarget g;
    g.Reset(cam.width, cam.height, true, true);
    g.EnableGBuffer();
    for (const RoomSurface& surface : room_) RenderMesh(cam, surface.View(), Lighting{}, &g);
    room_gbuffer_.push_back(std::move(g));
  }
  log->info(
      "scenario '{}': {} cameras {}x{} @ {} fps, actor '{}', clip {} ({} frames, map {}), {} "
      "lights",
      scenario.name, cameras_.size(), c.width, c.height, c.fps, actor_.name, scenario.motion.bvh,
      clip_poses_.size(), map_name, scenario.lighting.base.lights.size());
}

Eigen::VectorXd Simulator::PoseAt(double t) const {
  const double clip_t = scenario_.motion.start_s + scenario_.motion.speed * t;
  const double x =
      std::clamp(clip_t / clip_frame_time_s_, 0.0, static_cast<double>(clip_poses_.size() - 1));
  const int i0 = static_cast<int>(std::floor(x));
  const int i1 = std::min<int>(i0 + 1, static_cast<int>(clip_poses_.size()) - 1);
  const double w = x - i0;
  Eigen::VectorXd q = (1 - w) * clip_poses_[i0] + w * clip_poses_[i1];
  // Placement in the room: centre, rotate about z, move.
  const Skeleton& s = actor_.skeleton;
  const int tx = FindRootDof(s, DofType::kTx), ty = FindRootDof(s, DofType::kTy);
  const int yaw = FindRootDof(s, DofType::kRotation, Eigen::Vector3d::UnitZ());
  const double a = scenario_.motion.yaw_deg * M_PI / 180;
  if (tx >= 0 && ty >= 0) {
    const Eigen::Vector2d root_xy =
        s.joint(0).offset_m.head<2>() + Eigen::Vector2d(q(tx), q(ty)) + place_offset_;
    const Eigen::Vector2d p = Eigen::Rotation2Dd(a) * root_xy +
                              Eigen::Vector2d(scenario_.motion.place_x, scenario_.motion.place_y);
    q(tx) = p.x() - s.joint(0).offset_m.x();
    q(ty) = p.y() - s.joint(0).offset_m.y();
  }
  if (yaw >= 0) q(yaw) += a * s.dofs()[yaw].axis.z();
  return q;
}

MeshView Simulator::Distractor::View(const PosedMesh& posed) const {
  if (actor) {
    MeshView v = actor->View(posed);
    v.label_override = 0;  // a bystander is background
    return v;
  }
  return box.View(&posed);
}

Simulator::FrameGeometry Simulator::Geometry(double t) const {
  FrameGeometry g;
  const int n = scenario_.motion_blur.samples;
  const double period = 1.0 / scenario_.cameras.fps;
  for (int k = 0; k < n; ++k) {
    const double dt =
        n == 1 ? 0.0
               : scenario_.motion_blur.shutter * period * (static_cast<double>(k) / (n - 1) - 0.5);
    PosedMesh posed;
    actor_.PoseMesh(actor_.skeleton.ForwardKinematics(PoseAt(t + dt)), &posed);
    g.actor.push_back(std::move(posed));
  }
  for (const auto& d : distractors_) {
    const double a = 2 * M_PI * t / d->spec.period_s + d->spec.phase_deg * M_PI / 180;
    const Eigen::Vector3d at =
        d->spec.center + d->spec.radius_m * Eigen::Vector3d(std::cos(a), std::sin(a), 0);
    PosedMesh posed;
    if (d->actor) {
      const double x = std::clamp((d->spec.start_s + t) / d->frame_time_s, 0.0,
                                  static_cast<double>(d->poses.size() - 1));
      const int i0 = static_cast<int>(x),
                i1 = std::min<int>(i0 + 1, static_cast<int>(d->poses.size()) - 1);
      Eigen::VectorXd q = (1 - (x - i0)) * d->poses[i0] + (x - i0) * d->poses[i1];
      const Skeleton& sk = d->actor->skeleton;
      // Keep the bystander on its spot: its pelvis over `at`.
      const SkeletonState s0 = sk.ForwardKinematics(q);
      const int tx = FindRootDof(sk, DofType::kTx), ty = FindRootDof(sk, DofType::kTy);
      if (tx >= 0 && ty >= 0) {
        q(tx) += at.x() - s0.world_p[0].x();
        q(ty) += at.y() - s0.world_p[0].y();
      }
      d->actor->PoseMesh(sk.ForwardKinematics(q), &posed);
    } else {
      posed.vertices = d->box.mesh.vertices.colwise() + at;
      posed.normals = d->box.mesh.normals;
    }
    g.distractors.push_back(std::move(posed));
  }
  return g;
}

Simulator::CameraFrame Simulator::Render(int ci, double t, const FrameGeometry& geometry,
                                         std::uint64_t rng_seed) const {
  const Camera& cam = cameras_[ci];
  const Lighting lighting = scenario_.lighting.At(t);
  RenderTarget target;
  const RenderTarget& room = room_gbuffer_[ci];
  ShadeGBuffer(room, lighting, &target.color);
  target.labels = room.labels.clone();
  target.depth = room.depth.clone();
  for (size_t i = 0; i < distractors_.size(); ++i) {
    RenderMesh(cam, distractors_[i]->View(geometry.distractors[i]), lighting, &target);
  }
  const int n = static_cast<int>(geometry.actor.size());
  if (n == 1) {
    RenderMesh(cam, actor_.View(geometry.actor[0]), lighting, &target);
  } else {
    // Motion blur: average the colour over the shutter samples; labels and
    // depth of the middle sample.
    cv::Mat sum = cv::Mat::zeros(target.color.size(), CV_32FC3);
    RenderTarget middle;
    for (int k = 0; k < n; ++k) {
      RenderTarget sample;
      sample.color = target.color.clone();
      sample.labels = target.labels.clone();
      sample.depth = target.depth.clone();
      RenderMesh(cam, actor_.View(geometry.actor[k]), lighting, &sample);
      sum += sample.color;
      if (k == n / 2) middle = sample;
    }
    target.labels = middle.labels;
    target.depth = middle.depth;
    target.color = sum / n;
  }
  // Sensor: exposure x gain x white balance, sRGB, noise, 8 bits.
  CameraFrame out;
  out.labels = target.labels;
  out.depth = target.depth;
  out.image.create(cam.height, cam.width, CV_8UC3);
  cv::Mat noise(cam.height, cam.width, CV_32FC3);
  cv::RNG rng(rng_seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
  const auto& lut = SrgbTable();
  const Eigen::Vector3f g = camera_gain_rgb_[ci].cast<float>() * 4096.0f;
  // Noise sigma per 8-bit level: sqrt(read^2 + shot x level).
  std::array<float, 256> sigma{};
  for (int v = 0; v < 256; ++v) {
    sigma[v] =
        static_cast<float>(std::sqrt(scenario_.noise.read_sigma_dn * scenario_.noise.read_sigma_dn +
                                     scenario_.noise.shot_gain * v));
  }
  for (int y = 0; y < cam.height; ++y) {
    const cv::Vec3f* c = target.color.ptr<cv::Vec3f>(y);
    const cv::Vec3f* n = noise.ptr<cv::Vec3f>(y);
    cv::Vec3b* o = out.image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < cam.width; ++x) {
      for (int k = 0; k < 3; ++k) {
        const float lin = std::clamp(c[x][k] * g(k), 0.0f, 4096.0f);
        const float dn = lut[static_cast<int>(lin + 0.5f)];
        const float v = dn + n[x][k] * sigma[static_cast<int>(dn)];
        o[x][2 - k] = static_cast<std::uint8_t>(std::clamp(static_cast<int>(v + 0.5f), 0, 255));
      }
    }
  }
  return out;
}

Simulator::CameraFrame Simulator::RenderSessionFrame(int camera, int frame,
                                                     std::uint64_t seed) const {
  const double t = frame / scenario_.cameras.fps;
  return Render(camera, t, Geometry(t), NoiseSeed(seed, camera, frame));
}

SimulationStats Simulator::Run(const std::filesystem::path& out, const SimulationOptions& options,
                               const std::function<void(int, int)>& progress) {
  ThrowIfInvalid(options, "SimulationOptions");
  const auto t_start = std::chrono::steady_clock::now();
  const int frames = num_frames(options);
  const std::uint64_t seed =
      options.seed >= 0 ? static_cast<std::uint64_t>(options.seed) : scenario_.seed;
  const double fps = scenario_.cameras.fps;
  SessionInfo info;
  info.name = scenario_.name;
  info.fps = fps;
  info.codec = options.codec;
  info.actor = !scenario_.actor_makehuman.empty() ? "makehuman: " + scenario_.actor_makehuman
               : scenario_.actor == "default"     ? "default (generated)"
                                                  : scenario_.actor;
  info.has_gt = true;
  info.has_detections = true;
  const std::time_t now = std::time(nullptr);
  char date[32];
  std::strftime(date, sizeof(date), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  info.provenance = {{"generator", "stagecap simulate"},
                     {"scenario", scenario_.source},
                     {"seed", std::to_string(seed)},
                     {"motion", scenario_.motion.bvh},
                     {"created", date}};
  {
    std::vector<double> key_times;
    for (const auto& k : scenario_.lighting.keyframes) key_times.push_back(k.t);
    info.provenance["lighting_keyframes_s"] = fmt::format("{}", fmt::join(key_times, ","));
  }
  SessionWriter writer(out, info, cameras_);
  // The actor and its per-frame DOFs: what a pose prior or a tracker
  // initialised from ground truth needs (gt/dofs.jsonl, actor/actor.yaml).
  {
    // The tracker's SoG refined against the mesh (once per actor file).
    Actor tracked = actor_;
    RefineActorSogForTracking(&tracked);
    SaveActor(tracked, out / "actor/actor.yaml");
  }
  std::ofstream dofs_out(out / "gt/dofs.jsonl", std::ios::trunc);
  if (!dofs_out) throw std::runtime_error((out / "gt/dofs.jsonl").string() + ": cannot write");
  const Skeleton& sk = actor_.skeleton;
  const int nc = static_cast<int>(cameras_.size());
  std::vector<TimestampNs> last_ts(nc, -1);
  SimulationStats stats;
  std::vector<CameraFrame> rendered(nc);
  const ScenarioDetections& det = scenario_.detections;
  for (int f = 0; f < frames; ++f) {
    const double t = f / fps;
    const TimestampNs ts = FrameTimestampNs(f, fps);
    const SkeletonState state = sk.ForwardKinematics(PoseAt(t));
    const FrameGeometry geometry = Geometry(t);
    PoseFrame gt3d{f, ts, {}};
    const auto joints = sk.CanonicalPositions(state);
    for (int j = 0; j < kNumCanonicalJoints; ++j)
      gt3d.joints[std::string(kCanonicalJointNames[j])] = joints[j];
    writer.WriteGroundTruth3d(gt3d);
    {
      const Eigen::VectorXd q = PoseAt(t);
      std::string line = fmt::format("{{\"frame\": {}, \"timestamp_ns\": {}, \"dofs\": [", f, ts);
      for (int d = 0; d < q.size(); ++d) line += fmt::format("{}{:.9g}", d ? ", " : "", q(d));
      dofs_out << line << "]}\n";
    }

    // Cameras render and write in parallel (each writes only its own streams).
    std::vector<Eigen::Vector3d> shirt_sum(nc, Eigen::Vector3d::Zero());
    std::vector<double> shirt_count(nc, 0.0);
    tbb::parallel_for(0, nc, [&](int c) {
      const Camera& cam = cameras_[c];
      CameraFrame& cf = rendered[c];
      cf = Render(c, t, geometry, NoiseSeed(seed, c, f));
      // Timestamp with jitter, kept increasing.
      std::mt19937_64 rng = Stream(seed, c, f, 1);
      std::normal_distribution<double> jitter(0.0, scenario_.cameras.timestamp_jitter_ms * 1e6);
      TimestampNs cts =
          ts +
          (scenario_.cameras.timestamp_jitter_ms > 0 ? static_cast<TimestampNs>(jitter(rng)) : 0);
      cts = std::max(cts, last_ts[c] + 1);
      last_ts[c] = cts;
      writer.WriteFrame(c, f, cts, cf.image);
      writer.WriteLabels(c, cf.labels);
      // Ground-truth 2D with visibility, and detections.
      PoseFrame gt2d{f, cts, {}}, detections{f, cts, {}};
      std::vector<Eigen::Vector2d> uvs;
      for (int j = 0; j < kNumCanonicalJoints; ++j) {
        const Eigen::Vector3d p_cam = cam.cam_from_world * joints[j];
        if (p_cam.z() <= Camera::kMinDepthM) continue;
        const Eigen::Vector2d uv = cam.ImageFromCam(p_cam);
        uvs.push_back(uv);
      }
      Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e9), hi = Eigen::Vector2d::Constant(-1e9);
      for (const auto& uv : uvs) {
        lo = lo.cwiseMin(uv);
        hi = hi.cwiseMax(uv);
      }
      const Eigen::Vector2d pad = 0.15 * (hi - lo);
      std::mt19937_64 drng = Stream(seed, c, f, 2);
      std::uniform_real_distribution<double> u01(0, 1);
      std::normal_distribution<double> n01(0, 1);
      for (int j = 0; j < kNumCanonicalJoints; ++j) {
        const std::string name(kCanonicalJointNames[j]);
        const Eigen::Vector3d p_cam = cam.cam_from_world * joints[j];
        if (p_cam.z() <= Camera::kMinDepthM) continue;
        const Eigen::Vector2d uv = cam.ImageFromCam(p_cam);
        const bool inside = cam.IsInImage(uv);
        bool visible = false;
        if (inside) {
          const int px = static_cast<int>(std::lround(uv.x())),
                    py = static_cast<int>(std::lround(uv.y()));
          visible = p_cam.z() - cf.depth.at<float>(std::clamp(py, 0, cam.height - 1),
                                                   std::clamp(px, 0, cam.width - 1)) <
                    0.15;
        }
        gt2d.joints[name] = Eigen::Vector3d(uv.x(), uv.y(), visible ? 1.0 : 0.0);
        // Detection.
        if (!inside || u01(drng) < det.miss_prob) continue;
        if (DroppedOut(det, c, name, f / fps)) continue;
        Eigen::Vector2d d;
        double conf;
        if (u01(drng) < det.outlier_prob) {
          // One draw a statement: a call's argument order is unspecified (GCC draws the
          // last first, Clang the first); this is GCC's order, so sessions stay the same.
          const double fy = u01(drng), fx = u01(drng);
          d = Eigen::Vector2d(lo.x() - pad.x() + fx * (hi.x() - lo.x() + 2 * pad.x()),
                              lo.y() - pad.y() + fy * (hi.y() - lo.y() + 2 * pad.y()));
          conf = 0.1 + 0.4 * u01(drng);
        } else {
          const double sigma = det.sigma_px * (visible ? 1.0 : det.occluded_sigma_scale);
          const double ny = n01(drng), nx = n01(drng);  // GCC's order, as above
          d = uv + sigma * Eigen::Vector2d(nx, ny);
          conf = visible ? std::clamp(0.9 + 0.05 * n01(drng), 0.5, 1.0)
                         : std::clamp(det.occluded_confidence + 0.1 * n01(drng), 0.05, 0.8);
        }
        detections.joints[name] = Eigen::Vector3d(d.x(), d.y(), conf);
      }
      if (u01(drng) < det.swap_prob) {  // left/right confusion for the whole frame
        std::map<std::string, Eigen::Vector3d> swapped;
        for (const auto& [name, v] : detections.joints) {
          std::string other = name;
          if (name.rfind("l_", 0) == 0)
            other[0] = 'r';
          else if (name.rfind("r_", 0) == 0)
            other[0] = 'l';
          swapped[other] = v;
        }
        detections.joints = std::move(swapped);
      }
      writer.WriteGroundTruth2d(c, gt2d);
      writer.WriteDetections(c, detections);
      // Appearance statistics: mean sRGB of the shirt.
      const cv::Mat shirt_mask = cf.labels == kLabelShirt;
      const double n = cv::countNonZero(shirt_mask);
      if (n > 0) {
        const cv::Scalar m = cv::mean(cf.image, shirt_mask);
        shirt_sum[c] = n * Eigen::Vector3d(m[2], m[1], m[0]);
        shirt_count[c] = n;
      }
    });
    const double total_shirt = std::accumulate(shirt_count.begin(), shirt_count.end(), 0.0);
    const Eigen::Vector3d sum_rgb = std::accumulate(shirt_sum.begin(), shirt_sum.end(),
                                                    Eigen::Vector3d(Eigen::Vector3d::Zero()));
    stats.shirt_rgb.push_back(total_shirt > 0 ? Eigen::Vector3d(sum_rgb / total_shirt)
                                              : Eigen::Vector3d::Constant(-1));
    if (progress) progress(f + 1, frames);
  }
  writer.Close();
  stats.frames = frames;
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  // Appearance over time, next to the session.
  {
    std::filesystem::create_directories(out / "stats");
    std::ofstream csv(out / "stats/shirt_rgb.csv", std::ios::trunc);
    csv << "frame,r,g,b\n";
    for (size_t f = 0; f < stats.shirt_rgb.size(); ++f) {
      csv << fmt::format("{},{:.2f},{:.2f},{:.2f}\n", f, stats.shirt_rgb[f].x(),
                         stats.shirt_rgb[f].y(), stats.shirt_rgb[f].z());
    }
  }
  if (options.preview) {
    SessionReader reader(out);
    std::vector<std::int64_t> moments;
    const auto& keys = scenario_.lighting.keyframes;
    for (size_t k = 0; k + 1 < keys.size() && moments.size() < 3; ++k) {
      moments.push_back(std::clamp<std::int64_t>(
          std::llround(0.5 * (keys[k].t + keys[k + 1].t) * fps), 0, frames - 1));
    }
    if (moments.size() < 3) moments = {0, frames / 2, frames - 1};
    stats.preview = out / "preview.png";
    cv::imwrite(stats.preview.string(), ContactSheet(reader, moments));
  }
  return stats;
}

cv::Mat ContactSheet(SessionReader& session, const std::vector<std::int64_t>& frames,
                     int cell_width) {
  const auto& cams = session.cameras();
  const int cell_height = cell_width * cams[0].height / cams[0].width;
  cv::Mat sheet(cell_height * static_cast<int>(frames.size()),
                cell_width * static_cast<int>(cams.size()), CV_8UC3, cv::Scalar(0, 0, 0));
  for (size_t r = 0; r < frames.size(); ++r) {
    for (size_t c = 0; c < cams.size(); ++c) {
      cv::Mat img = session.ReadFrame(static_cast<int>(c), frames[r]);
      cv::resize(img, img, cv::Size(cell_width, cell_height), 0, 0, cv::INTER_AREA);
      cv::putText(img, fmt::format("{} f{}", cams[c].name, frames[r]), cv::Point(6, 18),
                  cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
      img.copyTo(sheet(cv::Rect(static_cast<int>(c) * cell_width, static_cast<int>(r) * cell_height,
                                cell_width, cell_height)));
    }
  }
  return sheet;
}

std::vector<Eigen::VectorXd> ReadGroundTruthDofs(const std::filesystem::path& session_dir,
                                                 std::int64_t frames) {
  const std::filesystem::path path = session_dir / "gt/dofs.jsonl";
  std::ifstream in(path);
  if (!in) {
    throw std::runtime_error(
        fmt::format("{}: missing (sessions written by `stagecap simulate` have ground-truth DOFs)",
                    path.string()));
  }
  std::vector<Eigen::VectorXd> out;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::vector<double> v;
    try {
      v = nlohmann::json::parse(line).at("dofs").get<std::vector<double>>();
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("{}:{}: {}", path.string(), n, e.what()));
    }
    out.push_back(Eigen::Map<const Eigen::VectorXd>(v.data(), v.size()));
  }
  if (static_cast<std::int64_t>(out.size()) < frames) {
    throw std::runtime_error(
        fmt::format("{}: {} lines for {} frames", path.string(), out.size(), frames));
  }
  return out;
}

}  // namespace stagecap
