#include "segmentation/pose_prior.h"

#include <cmath>
#include <random>

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include "body/render.h"
#include "body/skinning.h"
#include "core/options.h"

namespace stagecap {

bool PosePriorOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(samples, 0);
  STAGECAP_CHECK_OPTION_GE(rotation_sigma_deg, 0.0);
  STAGECAP_CHECK_OPTION_GE(translation_sigma_m, 0.0);
  STAGECAP_CHECK_OPTION_GT(resolution_scale, 0.0);
  STAGECAP_CHECK_OPTION_LE(resolution_scale, 1.0);
  STAGECAP_CHECK_OPTION_GE(max_render_pixels, 0);
  STAGECAP_CHECK_OPTION_GE(smoothing_px, 0.0);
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

PriorSamples SamplePriorPoses(const Actor& actor, const Eigen::VectorXd& predicted,
                              const Eigen::VectorXd& velocity, const PosePriorOptions& o,
                              std::uint64_t frame_seed) {
  return PriorSamplesFromPoses(actor, DrawPriorPoses(actor, predicted, velocity, o, frame_seed), o);
}

std::vector<Eigen::VectorXd> DrawPriorPoses(const Actor& actor, const Eigen::VectorXd& predicted,
                                            const Eigen::VectorXd& velocity,
                                            const PosePriorOptions& o, std::uint64_t frame_seed) {
  ThrowIfInvalid(o, "PosePriorOptions");
  const Skeleton& sk = actor.skeleton;
  std::mt19937_64 rng(o.seed * 1000003 + frame_seed);
  std::normal_distribution<double> n01(0, 1);
  // The draws in sequence (the same poses whatever the threads); the
  // kinematics and the skinning follow in parallel (PriorSamplesFromPoses).
  std::vector<Eigen::VectorXd> draws(o.samples, predicted);
  for (int s = 0; s < o.samples; ++s) {
    Eigen::VectorXd& q = draws[s];
    if (o.antithetic && s % 2 == 1) {  // the mirror of the previous draw
      q = 2 * predicted - draws[s - 1];
      continue;
    }
    for (int d = 0; d < sk.num_dofs(); ++d) {
      const bool rot = sk.dofs()[d].type == DofType::kRotation;
      const double base = rot ? o.rotation_sigma_deg * M_PI / 180 : o.translation_sigma_m;
      const double sigma =
          base + o.motion_gain * std::abs(velocity.size() == q.size() ? velocity(d) : 0.0);
      q(d) += sigma * n01(rng);
    }
  }
  for (Eigen::VectorXd& q : draws) q = sk.ClampToLimits(q);
  return draws;
}

PriorSamples PriorSamplesFromPoses(const Actor& actor, const std::vector<Eigen::VectorXd>& poses,
                                   const PosePriorOptions& o) {
  const Skeleton& sk = actor.skeleton;
  const int n = static_cast<int>(poses.size());
  PriorSamples out;
  out.poses = poses;
  out.states.resize(n);
  const bool mesh = o.renderer == PriorRenderer::kMesh && actor.low_res_mesh.num_faces() > 0;
  if (mesh) out.meshes.resize(n);
  const SkeletonState rest = sk.ForwardKinematics(sk.RestPose());
  tbb::parallel_for(0, n, [&](int s) {
    out.states[s] = sk.ForwardKinematics(out.poses[s]);
    // Labels need no normals: vertices only.
    if (mesh)
      SkinMesh(actor.low_res_mesh, actor.low_res_weights, rest, out.states[s],
               &out.meshes[s].vertices, nullptr);
  });
  return out;
}

PosePrior RenderPosePrior(const Actor& actor, const PriorSamples& samples, const Camera& camera,
                          int num_labels, const PosePriorOptions& o) {
  ThrowIfInvalid(o, "PosePriorOptions");
  CV_Assert(num_labels >= 1 && num_labels < 256);
  double scale = o.resolution_scale;
  if (o.max_render_pixels > 0) {
    const double pixels = static_cast<double>(camera.width) * camera.height;
    scale = std::min(scale, std::sqrt(o.max_render_pixels / pixels));
  }
  const Camera small = ScaleCamera(camera, scale);
  const int S = static_cast<int>(samples.states.size());
  const bool use_mesh = !samples.meshes.empty();
  PosePrior prior;
  prior.image_size = cv::Size(camera.width, camera.height);
  prior.h.resize(num_labels);
  // Per sample its footprint box in the small image (vertex or 1-sigma disc
  // bounds plus 2 px), then one buffer over their union.
  const cv::Rect small_image(0, 0, small.width, small.height);
  std::vector<cv::Rect> boxes(S);
  std::vector<std::vector<Gaussian2d>> splats(use_mesh ? 0 : S);
  std::vector<ProjectedVertices> projected(use_mesh ? S : 0);
  std::vector<std::uint8_t> near_plane(S, 0);  // a vertex too near: RenderMesh clips
  cv::Rect box_union;
  for (int s = 0; s < S; ++s) {
    Eigen::Vector2d lo(small.width, small.height), hi(-1, -1);
    if (use_mesh) {
      if (ProjectMeshVertices(small, samples.meshes[s].vertices, &projected[s])) {
        for (const Eigen::Vector2d& uv : projected[s].uv) {
          lo = lo.cwiseMin(uv);
          hi = hi.cwiseMax(uv);
        }
      } else {  // partly behind the camera: no bound from the vertices
        near_plane[s] = 1;
        lo.setZero();
        hi = Eigen::Vector2d(small.width, small.height);
      }
    } else {
      ProjectSog(actor.sog, samples.states[s], small, &splats[s]);
      for (const Gaussian2d& g : splats[s]) {
        const Eigen::Vector2d r = Eigen::Vector2d::Constant(g.sigma_px);
        lo = lo.cwiseMin(g.mean_px - r);
        hi = hi.cwiseMax(g.mean_px + r);
      }
    }
    if (hi.x() < lo.x()) continue;  // nothing in front of the camera
    const int x0 = static_cast<int>(std::floor(lo.x())) - 2,
              y0 = static_cast<int>(std::floor(lo.y())) - 2,
              x1 = static_cast<int>(std::ceil(hi.x())) + 3,
              y1 = static_cast<int>(std::ceil(hi.y())) + 3;
    boxes[s] = cv::Rect(x0, y0, x1 - x0, y1 - y0) & small_image;
    box_union = box_union.area() == 0 ? boxes[s] : (box_union | boxes[s]);
  }
  if (box_union.area() == 0) {  // the actor is in none of the samples' view
    for (auto& m : prior.h) m = cv::Mat(0, 0, CV_32F);
    return prior;
  }
  // Counts per foreground label over the union (integers: exact shares).
  std::vector<cv::Mat> counts(num_labels);
  for (int l = 1; l < num_labels; ++l) counts[l] = cv::Mat::zeros(box_union.size(), CV_16U);
  RenderTarget target;
  cv::Mat splat_labels;
  for (int s = 0; s < S; ++s) {
    const cv::Rect& b = boxes[s];
    if (b.area() == 0) continue;
    cv::Mat labels;  // the sample's box
    if (use_mesh) {
      target.Reset(b.width, b.height, false, true);
      const MeshView view = actor.View(samples.meshes[s], /*low_res=*/true);
      if (!near_plane[s]) {
        RasterizeMeshLabels(small, view, projected[s], b.tl(), &target);
      } else {  // RenderMesh clips at the near plane; the box is the whole image
        target.Reset(small.width, small.height, false, true);
        RenderMesh(small, view, Lighting{}, &target);
        target.labels = target.labels(b).clone();
      }
      labels = target.labels;
    } else {
      splat_labels.create(small.height, small.width, CV_8U);
      SplatSogLabels(splats[s], &splat_labels);
      labels = splat_labels(b);
    }
    const int ox = b.x - box_union.x, oy = b.y - box_union.y;
    for (int y = 0; y < b.height; ++y) {
      const std::uint8_t* l = labels.ptr<std::uint8_t>(y);
      for (int x = 0; x < b.width; ++x) {
        if (l[x] > 0 && l[x] < num_labels) ++counts[l[x]].at<std::uint16_t>(oy + y, ox + x);
      }
    }
  }
  // Shares at the small resolution, then to the full resolution with the
  // whole-image bilinear mapping (x_small = (x + 0.5) Ws / W - 0.5).
  const double sx = static_cast<double>(camera.width) / small.width,
               sy = static_cast<double>(camera.height) / small.height;
  const cv::Rect full_image(0, 0, camera.width, camera.height);
  const int fx0 = static_cast<int>(std::lround(box_union.x * sx)),
            fy0 = static_cast<int>(std::lround(box_union.y * sy));
  const int fx1 = static_cast<int>(std::lround((box_union.x + box_union.width) * sx)),
            fy1 = static_cast<int>(std::lround((box_union.y + box_union.height) * sy));
  prior.roi = cv::Rect(fx0, fy0, fx1 - fx0, fy1 - fy0) & full_image;
  cv::Mat background(box_union.size(), CV_32F, cv::Scalar(1.0f));
  std::vector<cv::Mat> shares(num_labels);
  for (int l = 1; l < num_labels; ++l) {
    counts[l].convertTo(shares[l], CV_32F, 1.0 / S);
    if (o.smoothing_px > 0)  // zero beyond the box, as the shares are
      cv::GaussianBlur(shares[l], shares[l], cv::Size(0, 0), o.smoothing_px, o.smoothing_px,
                       cv::BORDER_CONSTANT);
    background -= shares[l];
  }
  shares[0] = cv::max(background, 0.0f);
  for (int l = 0; l < num_labels; ++l) {
    cv::Mat up;
    if (sx == 1.0 && sy == 1.0) {
      up = shares[l];
    } else {
      cv::resize(shares[l], up, cv::Size(fx1 - fx0, fy1 - fy0), sx, sy, cv::INTER_LINEAR);
    }
    const cv::Rect inside = prior.roi - cv::Point(fx0, fy0);
    prior.h[l] = up(inside);  // a view of its own upsampled map: no copy
  }
  return prior;
}

std::vector<cv::Mat> PosePrior::MapsOver(const cv::Rect& rect) const {
  std::vector<cv::Mat> out(h.size());
  if (rect.area() > 0 && (rect & roi) == rect) {  // views, no copy
    for (size_t l = 0; l < h.size(); ++l) out[l] = h[l](rect - roi.tl());
    return out;
  }
  const cv::Rect inside = rect & roi;
  for (size_t l = 0; l < h.size(); ++l) {
    out[l] = cv::Mat(rect.size(), CV_32F, cv::Scalar(l == 0 ? 1.0f : 0.0f));
    if (inside.area() > 0) h[l](inside - roi.tl()).copyTo(out[l](inside - rect.tl()));
  }
  return out;
}

std::vector<cv::Mat> PosePrior::FullMaps() const {
  return MapsOver(cv::Rect(cv::Point(0, 0), image_size));
}

PosePrior PosePrior::FromFullMaps(const std::vector<cv::Mat>& maps) {
  CV_Assert(!maps.empty());
  PosePrior p;
  p.image_size = maps[0].size();
  p.roi = cv::boundingRect(maps[0] < 1.0f);
  p.h.resize(maps.size());
  for (size_t l = 0; l < maps.size(); ++l)
    p.h[l] = p.roi.area() > 0 ? maps[l](p.roi).clone() : cv::Mat(0, 0, CV_32F);
  return p;
}

cv::Rect PriorRegionOfInterest(const PosePrior& prior, int margin_px) {
  if (prior.roi.area() == 0 || prior.h.empty()) return {};
  cv::Rect roi = cv::boundingRect(prior.h[0] < 0.999f);
  if (roi.area() == 0) return {};
  roi += prior.roi.tl();
  roi.x -= margin_px;
  roi.y -= margin_px;
  roi.width += 2 * margin_px;
  roi.height += 2 * margin_px;
  return roi & cv::Rect(cv::Point(0, 0), prior.image_size);
}

std::vector<cv::Mat> ComputePosePrior(const Actor& actor, const Eigen::VectorXd& predicted,
                                      const Eigen::VectorXd& velocity, const Camera& camera,
                                      int num_labels, const PosePriorOptions& o,
                                      std::uint64_t frame_seed) {
  return RenderPosePrior(actor, SamplePriorPoses(actor, predicted, velocity, o, frame_seed), camera,
                         num_labels, o)
      .FullMaps();
}

}  // namespace stagecap
