// stagecap render --actor A --bvh CLIP --frame N --calib CALIB --out DIR
//
// Poses the actor with one frame of a retargeted clip and writes, per camera,
// the colour image, the label map (false colours and raw labels) and the
// projected SoG, for a look at the body model.
#include <filesystem>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "body/actor.h"
#include "body/retarget.h"
#include "core/calibration_io.h"
#include "core/camera_ring.h"
#include "core/logging.h"
#include "tools/stagecap/commands.h"

namespace stagecap::cli {
namespace {

struct RenderArgs {
  std::string actor = "default";
  std::string bvh;
  std::string joint_map = "auto";
  int frame = 0;
  std::string calib;
  std::string out;
  bool center = true;
};

Actor LoadOrBuildActor(const std::string& spec) {
  if (spec == "default") return BuildDefaultActor();
  return LoadActor(spec);
}

void Run(const RenderArgs& args) {
  const Actor actor = LoadOrBuildActor(args.actor);
  Eigen::VectorXd pose = actor.skeleton.RestPose();
  if (!args.bvh.empty()) {
    const BvhClip clip = ReadBvh(args.bvh);
    if (args.frame < 0 || args.frame >= clip.num_frames()) {
      throw std::runtime_error(fmt::format("--frame {}: {} has frames 0..{}", args.frame, args.bvh,
                                           clip.num_frames() - 1));
    }
    const JointMap map =
        args.joint_map == "auto" ? DetectJointMap(clip) : ReadJointMap(args.joint_map);
    const RetargetResult r = Retarget(clip, actor.skeleton, map);
    pose = r.poses[args.frame];
    if (args.center) {  // put the pelvis over the origin, keep its height
      const SkeletonState s = actor.skeleton.ForwardKinematics(pose);
      for (int d : actor.skeleton.joint(0).dofs) {
        const Dof& dof = actor.skeleton.dofs()[d];
        if (dof.type == DofType::kTx) pose(d) -= s.world_p[0].x();
        if (dof.type == DofType::kTy) pose(d) -= s.world_p[0].y();
      }
    }
  }
  std::vector<Camera> cameras;
  if (args.calib.empty()) {
    cameras = MakeCameraRing(CameraRingOptions{});
  } else {
    cameras = ReadCalibration(args.calib);
  }
  std::filesystem::create_directories(args.out);
  const SkeletonState state = actor.skeleton.ForwardKinematics(pose);
  PosedMesh posed;
  actor.PoseMesh(state, &posed);
  Lighting lighting;
  lighting.ambient_rgb = Eigen::Vector3d::Constant(0.3);
  Light key;
  key.direction_world = Eigen::Vector3d(-0.4, 0.6, -1.0).normalized();
  key.color_rgb = Eigen::Vector3d(1.0, 0.95, 0.9);
  key.intensity = 0.9;
  lighting.lights.push_back(key);
  for (const Camera& cam : cameras) {
    RenderTarget target;
    target.Reset(cam.width, cam.height, true, true, cv::Vec3f(0.18f, 0.18f, 0.2f));
    RenderMesh(cam, actor.View(posed), lighting, &target);
    std::vector<Gaussian2d> g2;
    ProjectSog(actor.sog, state, cam, &g2);
    cv::Mat sog_view = ToSrgb8(target.color);
    for (const Gaussian2d& g : g2) {
      cv::circle(sog_view, cv::Point2d(g.mean_px.x(), g.mean_px.y()),
                 std::max(1, static_cast<int>(g.sigma_px)), cv::Scalar(0, 255, 255), 1,
                 cv::LINE_AA);
    }
    const std::filesystem::path base = std::filesystem::path(args.out) / cam.name;
    cv::imwrite(base.string() + "_color.png", ToSrgb8(target.color));
    cv::imwrite(base.string() + "_labels.png", ColorizeLabels(target.labels));
    cv::imwrite(base.string() + "_labels_raw.png", target.labels);
    cv::imwrite(base.string() + "_sog.png", sog_view);
    fmt::print("{}: {}x{}, {} Gaussians in view -> {}_*.png\n", cam.name, cam.width, cam.height,
               g2.size(), base.string());
  }
}

}  // namespace

void RegisterRenderCommand(CLI::App& app) {
  auto args = std::make_shared<RenderArgs>();
  CLI::App* cmd = app.add_subcommand(
      "render", "Render the actor posed by a BVH frame into calibrated cameras (PNGs)");
  cmd->add_option("--actor", args->actor, "actor.yaml, or 'default' for the generated actor")
      ->capture_default_str();
  cmd->add_option("--bvh", args->bvh, "motion clip (BVH); without it the rest pose");
  cmd->add_option("--joint-map", args->joint_map, "auto | cmu | 3dsmax | map.yaml")
      ->capture_default_str();
  cmd->add_option("--frame", args->frame, "clip frame (0-based)")->capture_default_str();
  cmd->add_option("--calib", args->calib, "calibration.toml (default: a generated 4-camera ring)");
  cmd->add_option("--out", args->out, "output folder")->required();
  cmd->add_flag("!--no-center", args->center,
                "keep the clip's horizontal position (default: pelvis over the origin)");
  cmd->callback([args] { Run(*args); });
}

}  // namespace stagecap::cli
