#pragma once
// Image Sums-of-Gaussians (Stoll et al. 2011): an image is approximated by
// isotropic 2D Gaussians, one per leaf of a quad-tree.
//
// Label SoG (the method): the quad-tree over a material label image splits a
// block until it holds one label or reaches min_size_px; a leaf becomes a
// Gaussian at the block centre with sigma_px = sigma_scale x side (about half
// the side), carrying the block's (majority) label. Background leaves are
// dropped: they match no model Gaussian.
//
// Colour SoG (the BT baseline): the same over a colour image, splitting
// while the block's colour variance (summed over the channels of the HSV
// feature [s cos h, s sin h, v], values in [0, 1]) exceeds
// max_color_variance; leaves carry the block's mean colour (linear RGB in
// [0, 1], decoded from the 8-bit sRGB image, as the model's albedo colours).
//
// Only the region `roi` (pixels, clipped to the image) is decomposed: the
// tracker passes the area around the predicted projection.

#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace stagecap {

struct ImageGaussian {
  Eigen::Vector2d mean_px = Eigen::Vector2d::Zero();  // pixel centre coordinates
  double sigma_px = 1;
  std::uint8_t label = 0;                           // label SoG
  Eigen::Vector3d color = Eigen::Vector3d::Zero();  // colour SoG: mean RGB in [0, 1]
};

struct ImageSogOptions {
  int max_size_px = 32;  // root blocks (power of two), >= min_size_px
  // Smallest leaf, >= 1. 2 px leaves along the label boundaries are most of
  // a label SoG's Gaussians; full on harsh scored 2.83 cm over all joints
  // with 2 and 2.84 with 4, in 3/4 of the time.
  int min_size_px = 4;
  double sigma_scale = 0.5;
  double max_color_variance = 0.004;  // colour SoG split threshold
  bool Check() const;
};

// labels: CV_8U. Background (label 0) leaves are not returned.
std::vector<ImageGaussian> BuildLabelSog(const cv::Mat& labels, const cv::Rect& roi,
                                         const ImageSogOptions& options = {});

// image: CV_8UC3 BGR. Every leaf is returned (a colour SoG has no background).
std::vector<ImageGaussian> BuildColorSog(const cv::Mat& image, const cv::Rect& roi,
                                         const ImageSogOptions& options = {});

}  // namespace stagecap
