#include "segmentation/pose_prior.h"

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>

#include "body/render.h"
#include "core/options.h"

namespace stagecap {

bool PosePriorOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(samples, 0);
  STAGECAP_CHECK_OPTION_GE(rotation_sigma_deg, 0.0);
  STAGECAP_CHECK_OPTION_GE(translation_sigma_m, 0.0);
  STAGECAP_CHECK_OPTION_GT(resolution_scale, 0.0);
  STAGECAP_CHECK_OPTION_LE(resolution_scale, 1.0);
  return true;
}

Eigen::VectorXd PredictPose(const Eigen::VectorXd& prev, const Eigen::VectorXd& before) {
  return 2 * prev - before;
}

cv::Rect PriorRegionOfInterest(const std::vector<cv::Mat>& prior, int margin_px) {
  CV_Assert(!prior.empty());
  cv::Rect roi = cv::boundingRect(prior[0] < 0.999f);
  if (roi.area() == 0) return {};
  roi.x -= margin_px;
  roi.y -= margin_px;
  roi.width += 2 * margin_px;
  roi.height += 2 * margin_px;
  return roi & cv::Rect(0, 0, prior[0].cols, prior[0].rows);
}

cv::Mat MostLikelyLabels(const std::vector<cv::Mat>& prior) {
  CV_Assert(!prior.empty() && prior.size() < 256);
  cv::Mat labels(prior[0].size(), CV_8U, cv::Scalar(0));
  cv::Mat best = prior[0].clone();
  for (size_t l = 1; l < prior.size(); ++l) {
    CV_Assert(prior[l].size() == prior[0].size() && prior[l].type() == CV_32F);
    const cv::Mat better = prior[l] > best;
    labels.setTo(static_cast<int>(l), better);
    prior[l].copyTo(best, better);
  }
  return labels;
}

Camera ScaleCamera(const Camera& c, double k) {
  Camera s = c;
  s.width = std::max(1, static_cast<int>(std::lround(c.width * k)));
  s.height = std::max(1, static_cast<int>(std::lround(c.height * k)));
  const double kx = static_cast<double>(s.width) / c.width,
               ky = static_cast<double>(s.height) / c.height;
  s.fx *= kx;
  s.fy *= ky;
  s.cx = (c.cx + 0.5) * kx - 0.5;
  s.cy = (c.cy + 0.5) * ky - 0.5;
  return s;
}

std::vector<cv::Mat> ComputePosePrior(const Actor& actor, const Eigen::VectorXd& predicted,
                                      const Eigen::VectorXd& velocity, const Camera& camera,
                                      int num_labels, const PosePriorOptions& o,
                                      std::uint64_t frame_seed) {
  ThrowIfInvalid(o, "PosePriorOptions");
  const Camera small = ScaleCamera(camera, o.resolution_scale);
  std::vector<cv::Mat> counts(num_labels);
  for (auto& c : counts) c = cv::Mat::zeros(small.height, small.width, CV_32F);
  std::mt19937_64 rng(o.seed * 1000003 + frame_seed);
  std::normal_distribution<double> n01(0, 1);
  const Skeleton& sk = actor.skeleton;
  cv::Mat labels(small.height, small.width, CV_8U);
  std::vector<Gaussian2d> g2;
  const float inc = 1.0f / o.samples;
  const bool use_mesh = o.renderer == PriorRenderer::kMesh && actor.low_res_mesh.num_faces() > 0;
  PosedMesh posed;
  RenderTarget target;
  const SkeletonState rest = sk.ForwardKinematics(sk.RestPose());
  for (int s = 0; s < o.samples; ++s) {
    Eigen::VectorXd q = predicted;
    for (int d = 0; d < sk.num_dofs(); ++d) {
      const bool rot = sk.dofs()[d].type == DofType::kRotation;
      const double base = rot ? o.rotation_sigma_deg * M_PI / 180 : o.translation_sigma_m;
      const double sigma =
          base + o.motion_gain * std::abs(velocity.size() == q.size() ? velocity(d) : 0.0);
      q(d) += sigma * n01(rng);
    }
    q = sk.ClampToLimits(q);
    const SkeletonState state = sk.ForwardKinematics(q);
    // Only the sample's footprint is counted (foreground labels; the
    // background's share is the rest): the body covers a small part of the
    // image.
    Eigen::Vector2d lo(small.width, small.height), hi(-1, -1);
    if (use_mesh) {
      actor.PoseMesh(state, rest, &posed, /*low_res=*/true);
      target.Reset(small.width, small.height, false, true);
      RenderMesh(small, actor.View(posed, /*low_res=*/true), Lighting{}, &target);
      labels = target.labels;
      for (int i = 0; i < posed.vertices.cols(); ++i) {
        const auto uv = small.Project(posed.vertices.col(i));
        if (!uv) {  // behind the camera: no bound from the vertices
          lo.setZero();
          hi = Eigen::Vector2d(small.width, small.height);
          break;
        }
        lo = lo.cwiseMin(*uv);
        hi = hi.cwiseMax(*uv);
      }
    } else {
      ProjectSog(actor.sog, state, small, &g2);
      SplatSogLabels(g2, &labels);
      for (const Gaussian2d& g : g2) {
        const Eigen::Vector2d r = Eigen::Vector2d::Constant(g.sigma_px);
        lo = lo.cwiseMin(g.mean_px - r);
        hi = hi.cwiseMax(g.mean_px + r);
      }
    }
    const int x0 = std::max(0, static_cast<int>(std::floor(lo.x())) - 2),
              y0 = std::max(0, static_cast<int>(std::floor(lo.y())) - 2),
              x1 = std::min(small.width, static_cast<int>(std::ceil(hi.x())) + 3),
              y1 = std::min(small.height, static_cast<int>(std::ceil(hi.y())) + 3);
    for (int y = y0; y < y1; ++y) {
      const std::uint8_t* l = labels.ptr<std::uint8_t>(y);
      for (int x = x0; x < x1; ++x) {
        if (l[x] > 0 && l[x] < num_labels) counts[l[x]].at<float>(y, x) += inc;
      }
    }
  }
  counts[0].setTo(1.0f);
  for (int l = 1; l < num_labels; ++l) counts[0] -= counts[l];
  counts[0] = cv::max(counts[0], 0.0f);
  std::vector<cv::Mat> out(num_labels);
  for (int l = 0; l < num_labels; ++l)
    cv::resize(counts[l], out[l], cv::Size(camera.width, camera.height), 0, 0, cv::INTER_LINEAR);
  return out;
}

}  // namespace stagecap
