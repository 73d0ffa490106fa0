#pragma once
// Renders a calibration board (calibration/board.h) into a camera: exact
// ground truth for calibration tests and `stagecap calibrate simulate-board`.
//
// Per pixel, rays through `samples` x `samples` sub-pixel positions are cast
// with the camera's full model (distortion included), intersected with the
// board plane (world_from_board), and the printed board picture is sampled
// bilinearly; the average is the pixel (anti-aliased edges, so corner
// detection reaches sub-pixel accuracy as on real images). Rays that miss the
// board get the background grey (with an optional texture of low contrast);
// Gaussian noise of `noise_sigma` grey levels is added. Output CV_8U, the
// camera's size.

#include <cstdint>
#include <optional>
#include <vector>

#include <opencv2/core.hpp>

#include "calibration/board.h"
#include "core/camera.h"

namespace stagecap {

struct BoardRenderOptions {
  int samples = 3;           // per pixel side, >= 1
  int px_per_square = 64;    // resolution of the board picture, >= 8
  double background = 110;   // grey level
  double noise_sigma = 1.0;  // grey levels, >= 0
  std::uint64_t seed = 1;
  bool Check() const;
};

cv::Mat RenderBoard(const Camera& camera, const BoardOptions& board,
                    const Rigid3d& world_from_board, const BoardRenderOptions& options = {});

// Corners of the board that project inside the image and in front of the
// camera (ids, distorted pixels): the exact answer a detector should give.
std::vector<std::pair<int, Eigen::Vector2d>> ProjectBoardCorners(const Camera& camera,
                                                                 const BoardOptions& board,
                                                                 const Rigid3d& world_from_board);

// Random board poses in front of a camera (for intrinsics): tilted by up to
// `max_tilt_deg`, at distances in [min_distance_m, max_distance_m], placed so
// the whole board projects inside the image. Deterministic for a seed.
std::vector<Rigid3d> RandomBoardPoses(const Camera& camera, const BoardOptions& board, int count,
                                      double min_distance_m, double max_distance_m,
                                      double max_tilt_deg, std::uint64_t seed);

}  // namespace stagecap
