#include "tracking/sog_colors.h"

#include <catch2/catch.hpp>

#include "body/render.h"
#include "core/camera_ring.h"

namespace stagecap {
namespace {

// Under a coloured flat light the learned colours are the lit colours
// (albedo x light), which the actor file's albedo is not.
TEST_CASE("SoG colours learned from images at a known pose are the lit colours") {
  Actor actor = BuildDefaultActor();
  const Skeleton& sk = actor.skeleton;
  CameraRingOptions ro;
  ro.look_at_world = {0, 0, 0.95};
  const std::vector<Camera> cams = MakeCameraRing(ro);
  Eigen::VectorXd q = sk.RestPose();
  q(sk.joint(sk.JointIndex("l_shoulder")).dofs[0]) -= 1.0;
  q(sk.joint(sk.JointIndex("r_shoulder")).dofs[0]) += 1.0;
  const Eigen::Vector3d light(0.9, 0.55, 0.3);
  Lighting lighting;
  lighting.ambient_rgb = light;
  PosedMesh posed;
  actor.PoseMesh(sk.ForwardKinematics(q), &posed);
  std::vector<cv::Mat> images;
  for (const Camera& cam : cams) {
    RenderTarget t;
    t.Reset(cam.width, cam.height, true, false, cv::Vec3f(0.2f, 0.8f, 0.2f));
    RenderMesh(cam, actor.View(posed), lighting, &t);
    images.push_back(ToSrgb8(t.color));
  }
  images[3] = cv::Mat();  // a missing view is skipped
  const SogBody albedo = actor.sog;
  // No view at all: nothing learned, nothing changed (the tracker tries
  // again on the next frame).
  const std::vector<cv::Mat> none(cams.size());
  CHECK(LearnSogColors(q, cams, none, &actor) == 0);
  for (int i = 0; i < actor.sog.size(); ++i)
    CHECK(actor.sog.gaussians[i].color_rgb == albedo.gaussians[i].color_rgb);
  const int learned = LearnSogColors(q, cams, images, &actor);
  CHECK(learned >= 0.9 * actor.sog.size());
  double error_lit = 0, error_albedo = 0;
  int n = 0;
  for (int i = 0; i < actor.sog.size(); ++i) {
    const Eigen::Vector3d& c = actor.sog.gaussians[i].color_rgb;
    const Eigen::Vector3d lit = albedo.gaussians[i].color_rgb.cwiseProduct(light);
    if (c == albedo.gaussians[i].color_rgb) continue;  // not seen
    error_lit += (c - lit).norm();
    error_albedo += (c - albedo.gaussians[i].color_rgb).norm();
    ++n;
  }
  REQUIRE(n == learned);
  error_lit /= n;
  error_albedo /= n;
  INFO("mean RGB distance to the lit colour " << error_lit << ", to the albedo " << error_albedo);
  // Textured materials vary around their mean colour; the green background
  // must not leak in (it would pull the distance up).
  CHECK(error_lit < 0.03);
  CHECK(error_albedo > 2 * error_lit);
}

}  // namespace
}  // namespace stagecap
