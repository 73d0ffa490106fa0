#include "tracking/sog_colors.h"

#include <algorithm>
#include <cmath>

#include "body/render.h"
#include "core/options.h"

namespace stagecap {

bool SogColorOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(disc_scale, 0.0);
  STAGECAP_CHECK_OPTION_GT(depth_tolerance_sigmas, 0.0);
  STAGECAP_CHECK_OPTION_GE(min_pixels, 1);
  return true;
}

int LearnSogColors(const Eigen::VectorXd& dofs, const std::vector<Camera>& cameras,
                   const std::vector<cv::Mat>& images_bgr, Actor* actor, const SogColorOptions& o) {
  ThrowIfInvalid(o, "SogColorOptions");
  const std::array<double, 256>& linear = SrgbByteToLinearTable();
  const SkeletonState state = actor->skeleton.ForwardKinematics(dofs);
  PosedMesh posed;
  actor->PoseMesh(state, &posed);
  SogBody& sog = actor->sog;
  std::vector<std::vector<Eigen::Vector3d>> samples(sog.size());
  for (size_t v = 0; v < cameras.size() && v < images_bgr.size(); ++v) {
    const cv::Mat& image = images_bgr[v];
    if (image.empty()) continue;
    CV_Assert(image.type() == CV_8UC3);
    const Camera& cam = cameras[v];
    RenderTarget target;
    target.Reset(cam.width, cam.height, false, true);
    RenderMesh(cam, actor->View(posed), Lighting{}, &target);
    const double f = 0.5 * (cam.fx + cam.fy);
    for (int i = 0; i < sog.size(); ++i) {
      const SogGaussian& g = sog.gaussians[i];
      const Eigen::Vector3d p_cam =
          cam.cam_from_world * (state.world_p[g.joint] + state.world_R[g.joint] * g.offset_m);
      if (p_cam.z() <= Camera::kMinDepthM) continue;
      const Eigen::Vector2d uv = cam.ImageFromCam(p_cam, nullptr);
      const double r = o.disc_scale * g.sigma_m * f / p_cam.z();
      const double tolerance = o.depth_tolerance_sigmas * g.sigma_m + 0.02;
      const int x0 = std::max(0, static_cast<int>(std::floor(uv.x() - r)));
      const int x1 =
          std::min(std::min(image.cols, cam.width) - 1, static_cast<int>(std::ceil(uv.x() + r)));
      const int y0 = std::max(0, static_cast<int>(std::floor(uv.y() - r)));
      const int y1 =
          std::min(std::min(image.rows, cam.height) - 1, static_cast<int>(std::ceil(uv.y() + r)));
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      int n = 0;
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          if ((Eigen::Vector2d(x, y) - uv).squaredNorm() > r * r) continue;
          if (target.labels.at<std::uint8_t>(y, x) != g.label) continue;
          // The surface of a ball of radius sigma is about sigma in front
          // of its centre; an occluder is further in front.
          const double dz = p_cam.z() - target.depth.at<float>(y, x);
          if (dz > tolerance || dz < -g.sigma_m) continue;
          const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
          sum += Eigen::Vector3d(linear[p[2]], linear[p[1]], linear[p[0]]);
          ++n;
        }
      }
      if (n >= o.min_pixels) samples[i].push_back(sum / n);
    }
  }
  int learned = 0;
  for (int i = 0; i < sog.size(); ++i) {
    std::vector<Eigen::Vector3d>& s = samples[i];
    if (s.empty()) continue;
    Eigen::Vector3d median;
    for (int c = 0; c < 3; ++c) {
      std::vector<double> ch;
      for (const Eigen::Vector3d& x : s) ch.push_back(x(c));
      std::nth_element(ch.begin(), ch.begin() + ch.size() / 2, ch.end());
      median(c) = ch[ch.size() / 2];
    }
    sog.gaussians[i].color_rgb = median;
    ++learned;
  }
  return learned;
}

}  // namespace stagecap
