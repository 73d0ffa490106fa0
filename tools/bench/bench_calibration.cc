// Bundle adjustment speed of the calibration (printed figures, never asserted):
// cameras on a ring around a person-sized volume, N frames x 19 joints as the
// 3D points, detections with 2 px noise; the cameras start perturbed (1 deg,
// 5 cm) and the points are re-triangulated from them; BundleAdjustPoints
// refines everything. Also the whole person calibration (essential matrix,
// PnP registration, BA rounds, world frame) on the same data.
#include <chrono>
#include <cstdio>
#include <random>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "calibration/bundle_adjustment.h"
#include "calibration/extrinsics.h"
#include "core/camera_ring.h"
#include "core/joints.h"
#include "core/random.h"

using namespace stagecap;

int main(int argc, char** argv) {
  CLI::App app{"bench_calibration"};
  int frames = 300;
  app.add_option("--frames", frames, "frames (x 19 joints = points)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  fmt::print("bundle adjustment: {} frames x {} joints, 2 px noise, 1 thread\n", frames,
             kNumCanonicalJoints);
  fmt::print("{:>7} {:>8} {:>12} {:>10} {:>12} {:>8} {:>14}\n", "cameras", "points", "observations",
             "BA_s", "rms_px", "iters", "person_total_s");
  for (int n : {4, 8}) {
    CameraRingOptions ro;
    ro.num_cameras = n;
    ro.radius_m = 3.6;
    ro.height_m = 1.7;
    ro.look_at_world = Eigen::Vector3d(0, 0, 0.95);
    ro.start_angle_deg = 30;
    ro.horizontal_fov_deg = 62;
    const std::vector<Camera> truth = MakeCameraRing(ro);
    std::mt19937_64 rng(1);
    std::normal_distribution<double> n01(0, 1);
    std::uniform_real_distribution<double> u(-1, 1);
    std::vector<Eigen::Vector3d> points;
    PersonDetections det;
    for (auto name : kCanonicalJointNames) det.joint_names.emplace_back(name);
    det.per_camera.resize(n);
    std::vector<PointObservation2d> obs;
    for (int f = 0; f < frames; ++f) {
      const Eigen::Vector3d body(1.2 * std::cos(f * 0.02), 1.2 * std::sin(f * 0.02), 0);
      for (int j = 0; j < kNumCanonicalJoints; ++j) {
        const Eigen::Vector2d xy = 0.25 * DrawVector<2>(u, rng);
        const Eigen::Vector3d p =
            body + Eigen::Vector3d(xy.x(), xy.y(), 1.7 * j / (kNumCanonicalJoints - 1.0));
        for (int c = 0; c < n; ++c) {
          const auto uv = truth[c].Project(p);
          if (!uv || !truth[c].IsInImage(*uv)) continue;
          const Eigen::Vector2d d = *uv + 2.0 * DrawVector<2>(n01, rng);
          obs.push_back({c, static_cast<int>(points.size()), d, 1.0});
          det.per_camera[c].push_back({f, j, d, 0.9});
        }
        points.push_back(p + 0.02 * DrawVector<3>(n01, rng));
      }
    }
    std::vector<Camera> cams = truth;
    for (int c = 1; c < n; ++c) {
      const Eigen::Matrix3d dr =
          Eigen::AngleAxisd(M_PI / 180, DrawVector<3>(u, rng).normalized())
              .toRotationMatrix();
      cams[c].cam_from_world = Rigid3d(
          dr * cams[c].cam_from_world.RotationMatrix(),
          cams[c].cam_from_world.translation + 0.05 * DrawVector<3>(u, rng));
    }
    BundleAdjustmentOptions bo;
    bo.scale_anchor_a = 0;  // the scale gauge (camera 0 fixed fixes the rest)
    bo.scale_anchor_b = 1;
    const BundleAdjustmentSummary s = BundleAdjustPoints(cams, points, obs, {0}, bo);
    std::vector<Camera> unposed = truth;
    for (Camera& c : unposed) c.cam_from_world = Rigid3d();
    const auto t0 = std::chrono::steady_clock::now();
    PersonExtrinsicsOptions po;
    ExtrinsicsFromPerson(unposed, det, po);
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    fmt::print("{:>7} {:>8} {:>12} {:>10.3f} {:>5.2f}->{:<5.2f} {:>8} {:>14.2f}\n", n, s.points,
               s.observations, s.seconds, s.initial_rms_px, s.final_rms_px, s.iterations, total);
  }
  return 0;
}
