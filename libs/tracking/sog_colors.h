#pragma once
// The BT baseline's appearance model (Stoll et al. 2011): each model
// Gaussian's colour is taken from the images at a known pose (the first
// tracked frame), so the colour SoG energy compares like with like: the
// camera's colour response and the light at the start, not the actor file's
// albedo.
//
// Per view, a Gaussian is sampled where the actor's mesh, rendered at that
// pose, shows the Gaussian's own material no more than
// depth_tolerance_sigmas x sigma_m + 2 cm in front of its centre (and at
// most sigma_m behind it: the Gaussian is on the visible surface, not behind
// another limb), inside a disc of radius
// disc_scale x sigma_px around its projected centre; with at least
// min_pixels such pixels the view's mean linear RGB is one sample. The
// Gaussian's colour becomes the per-channel median over its samples; a
// Gaussian seen in no view keeps its colour.

#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "body/actor.h"
#include "core/camera.h"

namespace stagecap {

struct SogColorOptions {
  double disc_scale = 0.5;              // > 0
  double depth_tolerance_sigmas = 1.5;  // > 0
  int min_pixels = 4;                   // >= 1
  bool Check() const;
};

// images_bgr[v]: CV_8UC3 sRGB of cameras[v] (empty = skip the view).
// Updates actor->sog colours (linear RGB in [0, 1]); returns how many
// Gaussians were seen in at least one view.
int LearnSogColors(const Eigen::VectorXd& dofs, const std::vector<Camera>& cameras,
                   const std::vector<cv::Mat>& images_bgr, Actor* actor,
                   const SogColorOptions& options = {});

}  // namespace stagecap
