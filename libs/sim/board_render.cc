#include "sim/board_render.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "core/check.h"

namespace stagecap {

bool BoardRenderOptions::Check() const {
  return samples >= 1 && px_per_square >= 8 && noise_sigma >= 0;
}

cv::Mat RenderBoard(const Camera& camera, const BoardOptions& board,
                    const Rigid3d& world_from_board, const BoardRenderOptions& options) {
  STAGECAP_CHECK(options.Check() && board.Check());
  Eigen::Matrix<double, 2, 3> pic_from_board;
  const cv::Mat pic = DrawBoard(board, options.px_per_square, &pic_from_board);
  const Rigid3d cam_from_board = camera.cam_from_world * world_from_board;
  const Rigid3d board_from_cam = cam_from_board.Inverse();
  const Eigen::Matrix3d r = board_from_cam.RotationMatrix();
  const Eigen::Vector3d o = board_from_cam.translation;  // camera centre, board frame
  cv::Mat out(camera.height, camera.width, CV_8U);
  const int s = options.samples;
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<double> noise(0.0, options.noise_sigma);
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      double sum = 0;
      for (int sy = 0; sy < s; ++sy) {
        for (int sx = 0; sx < s; ++sx) {
          const Eigen::Vector2d uv(u - 0.5 + (sx + 0.5) / s, v - 0.5 + (sy + 0.5) / s);
          const Eigen::Vector2d xn = camera.NormalizedFromImage(uv);
          const Eigen::Vector3d d = r * Eigen::Vector3d(xn.x(), xn.y(), 1.0);
          double value = options.background;
          if (std::abs(d.z()) > 1e-12) {
            const double lambda = -o.z() / d.z();
            if (lambda > 0) {
              const Eigen::Vector3d p = o + lambda * d;
              const Eigen::Vector2d q = pic_from_board * Eigen::Vector3d(p.x(), p.y(), 1.0);
              const double qx = q.x(), qy = q.y();
              if (qx >= 0 && qy >= 0 && qx < pic.cols - 1 && qy < pic.rows - 1) {
                const int x0 = static_cast<int>(qx), y0 = static_cast<int>(qy);
                const double ax = qx - x0, ay = qy - y0;
                const auto at = [&](int y, int x) { return double(pic.at<std::uint8_t>(y, x)); };
                // Print contrast: black 30, white 220.
                const double g = (1 - ay) * ((1 - ax) * at(y0, x0) + ax * at(y0, x0 + 1)) +
                                 ay * ((1 - ax) * at(y0 + 1, x0) + ax * at(y0 + 1, x0 + 1));
                value = 30.0 + g * (190.0 / 255.0);
              }
            }
          }
          sum += value;
        }
      }
      const double g = sum / (s * s) + (options.noise_sigma > 0 ? noise(rng) : 0.0);
      out.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(std::clamp(std::lround(g), 0L, 255L));
    }
  }
  return out;
}

std::vector<std::pair<int, Eigen::Vector2d>> ProjectBoardCorners(const Camera& camera,
                                                                 const BoardOptions& board,
                                                                 const Rigid3d& world_from_board) {
  std::vector<std::pair<int, Eigen::Vector2d>> out;
  for (int id = 0; id < board.NumCorners(); ++id) {
    const auto uv = camera.Project(world_from_board * board.ObjectPoint(id));
    if (uv && camera.IsInImage(*uv)) out.emplace_back(id, *uv);
  }
  return out;
}

std::vector<Rigid3d> RandomBoardPoses(const Camera& camera, const BoardOptions& board, int count,
                                      double min_distance_m, double max_distance_m,
                                      double max_tilt_deg, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const Eigen::Vector3d centre_board(
      0.5 * (board.CornerCols() - 1) * board.square_m,
      0.5 * (board.NumCorners() / board.CornerCols() - 1) * board.square_m, 0);
  const Rigid3d world_from_cam = camera.cam_from_world.Inverse();
  std::vector<Rigid3d> poses;
  for (int attempt = 0; attempt < 2000 * count && static_cast<int>(poses.size()) < count;
       ++attempt) {
    const double dist = min_distance_m + (max_distance_m - min_distance_m) * u01(rng);
    const double tilt = max_tilt_deg * M_PI / 180.0 * u01(rng);
    const double dir = 2 * M_PI * u01(rng);
    const double spin = (u01(rng) - 0.5) * M_PI / 3;
    // Board centre somewhere in the view.
    // One draw a statement: a call's argument order is unspecified (GCC draws the
    // last first, Clang the first); this is GCC's order, so sessions stay the same.
    const double v_frac = u01(rng), u_frac = u01(rng);
    const Eigen::Vector2d uv(camera.width * (0.1 + 0.8 * u_frac),
                             camera.height * (0.1 + 0.8 * v_frac));
    const Eigen::Vector2d xn = camera.NormalizedFromImage(uv);
    const Eigen::Vector3d c_cam = Eigen::Vector3d(xn.x(), xn.y(), 1.0).normalized() * dist;
    const Eigen::Matrix3d r =
        (Eigen::AngleAxisd(tilt, Eigen::Vector3d(std::cos(dir), std::sin(dir), 0)) *
         Eigen::AngleAxisd(spin, Eigen::Vector3d::UnitZ()))
            .toRotationMatrix();
    const Rigid3d cam_from_board(r, c_cam - r * centre_board);
    const Rigid3d world_from_board = world_from_cam * cam_from_board;
    // Whole board inside (with a margin) and in front.
    bool inside = true;
    for (int id = 0; id < board.NumCorners() && inside; ++id) {
      const auto p = camera.Project(world_from_board * board.ObjectPoint(id));
      inside = p && p->x() > 15 && p->y() > 15 && p->x() < camera.width - 16 &&
               p->y() < camera.height - 16;
    }
    if (inside) poses.push_back(world_from_board);
  }
  return poses;
}

}  // namespace stagecap
