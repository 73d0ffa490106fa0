#include "tracking/image_sog.h"

#include <cmath>

#include <opencv2/imgproc.hpp>

#include "body/render.h"
#include "core/options.h"

namespace stagecap {

bool ImageSogOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(min_size_px, 1);
  STAGECAP_CHECK_OPTION_GE(max_size_px, min_size_px);
  STAGECAP_CHECK_OPTION_GT(sigma_scale, 0.0);
  STAGECAP_CHECK_OPTION_GT(max_color_variance, 0.0);
  return true;
}

namespace {

// Sum over [x0, x1) x [y0, y1) of an integral image (CV_32S or CV_64F).
template <typename T>
double BoxSum(const cv::Mat& integral, int x0, int y0, int x1, int y1) {
  return static_cast<double>(integral.at<T>(y1, x1)) - integral.at<T>(y0, x1) -
         integral.at<T>(y1, x0) + integral.at<T>(y0, x0);
}

// Depth-first quad-tree over the root blocks of `roi`; `leaf(x0, y0, x1, y1,
// forced, side)` returns true when the block is a leaf (and emits it); side:
// the block's unclipped side (max_size_px halved per level).
template <typename LeafFn>
void QuadTree(const cv::Rect& roi, const ImageSogOptions& o, LeafFn&& leaf) {
  struct Block {
    int x0, y0, size;
  };
  std::vector<Block> stack;
  for (int y = roi.y; y < roi.y + roi.height; y += o.max_size_px) {
    for (int x = roi.x; x < roi.x + roi.width; x += o.max_size_px)
      stack.push_back({x, y, o.max_size_px});
  }
  while (!stack.empty()) {
    const Block b = stack.back();
    stack.pop_back();
    const int x1 = std::min(b.x0 + b.size, roi.x + roi.width);
    const int y1 = std::min(b.y0 + b.size, roi.y + roi.height);
    if (x1 <= b.x0 || y1 <= b.y0) continue;
    if (leaf(b.x0, b.y0, x1, y1, /*forced=*/b.size <= o.min_size_px, b.size)) continue;
    const int h = b.size / 2;
    stack.push_back({b.x0, b.y0, h});
    stack.push_back({b.x0 + h, b.y0, h});
    stack.push_back({b.x0, b.y0 + h, h});
    stack.push_back({b.x0 + h, b.y0 + h, h});
  }
}

ImageGaussian LeafGaussian(int x0, int y0, int x1, int y1, double sigma_scale) {
  ImageGaussian g;
  // Pixel centres: a block [x0, x1) spans x0 - 0.5 .. x1 - 0.5.
  g.mean_px = Eigen::Vector2d(0.5 * (x0 + x1) - 0.5, 0.5 * (y0 + y1) - 0.5);
  g.sigma_px = sigma_scale * std::sqrt(static_cast<double>((x1 - x0) * (y1 - y0)));
  return g;
}

}  // namespace

std::vector<ImageGaussian> BuildLabelSog(const cv::Mat& labels, const cv::Rect& roi_in,
                                         const ImageSogOptions& o) {
  ThrowIfInvalid(o, "ImageSogOptions");
  CV_Assert(labels.type() == CV_8U);
  const cv::Rect roi = roi_in & cv::Rect(0, 0, labels.cols, labels.rows);
  std::vector<ImageGaussian> out;
  if (roi.area() == 0) return out;
  // The smallest blocks the quad-tree visits (sides max, max / 2, ...; a
  // block at or below min_size_px is a forced leaf): cells of that side on
  // the grid from the ROI's corner (the last row / column clipped).
  int cell = o.max_size_px;
  while (cell > o.min_size_px) cell /= 2;
  cell = std::max(cell, 1);
  const int CW = (roi.width + cell - 1) / cell, CH = (roi.height + cell - 1) / cell;
  // Per cell its majority label (the lowest on ties) and whether it is
  // uniform, from one pass over the pixels; per level above (side cell x
  // 2^k) whether the block is uniform and its label, from its children.
  // kMixed marks a non-uniform block. Replaces one integral image per
  // label: the same leaves in the same order.
  constexpr int kMixed = -1;
  double max_label = 0;
  cv::minMaxLoc(labels(roi), nullptr, &max_label);
  const int L = static_cast<int>(max_label) + 1;
  std::vector<std::vector<int>> level(1, std::vector<int>(static_cast<size_t>(CW) * CH));
  std::vector<std::uint8_t> majority(static_cast<size_t>(CW) * CH, 0);
  {
    std::vector<int> counts(static_cast<size_t>(CW) * L);
    for (int cy = 0; cy < CH; ++cy) {
      const int y0 = roi.y + cy * cell, y1 = std::min(y0 + cell, roi.y + roi.height);
      std::fill(counts.begin(), counts.end(), 0);
      for (int y = y0; y < y1; ++y) {
        const std::uint8_t* row = labels.ptr<std::uint8_t>(y) + roi.x;
        for (int cx = 0; cx < CW; ++cx) {
          int* c = &counts[static_cast<size_t>(cx) * L];
          for (int x = cx * cell; x < std::min((cx + 1) * cell, roi.width); ++x) ++c[row[x]];
        }
      }
      for (int cx = 0; cx < CW; ++cx) {
        const int* c = &counts[static_cast<size_t>(cx) * L];
        const int area = (std::min((cx + 1) * cell, roi.width) - cx * cell) * (y1 - y0);
        int best = 0;
        for (int l = 1; l < L; ++l) {
          if (c[l] > c[best]) best = l;
        }
        majority[cy * CW + cx] = static_cast<std::uint8_t>(best);
        level[0][cy * CW + cx] = c[best] == area ? best : kMixed;
      }
    }
  }
  std::vector<int> level_w(1, CW), level_h(1, CH);
  for (int side = cell * 2; side <= o.max_size_px; side *= 2) {
    const std::vector<int>& below = level.back();
    const int bw = level_w.back(), bh = level_h.back();
    const int w = (bw + 1) / 2, h = (bh + 1) / 2;
    std::vector<int> up(static_cast<size_t>(w) * h);
    for (int by = 0; by < h; ++by) {
      for (int bx = 0; bx < w; ++bx) {
        int label = below[(2 * by) * bw + 2 * bx];
        for (int k = 1; k < 4 && label != kMixed; ++k) {
          const int x = 2 * bx + (k & 1), y = 2 * by + (k >> 1);
          if (x >= bw || y >= bh) continue;  // clipped by the ROI: no such child
          if (below[y * bw + x] != label) label = kMixed;
        }
        up[by * w + bx] = label;
      }
    }
    level.push_back(std::move(up));
    level_w.push_back(w);
    level_h.push_back(h);
  }
  QuadTree(roi, o, [&](int x0, int y0, int x1, int y1, bool forced, int side) {
    int k = 0;
    for (int s = cell; s < side; s *= 2) ++k;
    const int bx = (x0 - roi.x) / side, by = (y0 - roi.y) / side;
    int label = level[k][by * level_w[k] + bx];
    if (label == kMixed) {
      if (!forced) return false;  // mixed: split
      label = majority[by * level_w[0] + bx];
    }
    if (label != 0) {
      ImageGaussian g = LeafGaussian(x0, y0, x1, y1, o.sigma_scale);
      g.label = static_cast<std::uint8_t>(label);
      out.push_back(g);
    }
    return true;
  });
  return out;
}

std::vector<ImageGaussian> BuildColorSog(const cv::Mat& image, const cv::Rect& roi_in,
                                         const ImageSogOptions& o) {
  ThrowIfInvalid(o, "ImageSogOptions");
  CV_Assert(image.type() == CV_8UC3);
  const cv::Rect roi = roi_in & cv::Rect(0, 0, image.cols, image.rows);
  std::vector<ImageGaussian> out;
  if (roi.area() == 0) return out;
  // Feature [s cos h, s sin h, v] for the variance test, linear RGB for the
  // colour (the model's colours are linear albedo; the image is sRGB).
  const std::array<double, 256>& linear = SrgbByteToLinearTable();
  const cv::Mat bgr = image(roi);
  cv::Mat feature(bgr.size(), CV_64FC3), rgb(bgr.size(), CV_64FC3);
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      const double b = p[0] / 255.0, g = p[1] / 255.0, r = p[2] / 255.0;
      const double mx = std::max({r, g, b}), mn = std::min({r, g, b});
      const double s = mx > 0 ? (mx - mn) / mx : 0;
      const double alpha = r - 0.5 * (g + b), beta = 0.8660254037844386 * (g - b);
      const double norm = std::hypot(alpha, beta);
      const double ch = norm > 1e-12 ? alpha / norm : 1, sh = norm > 1e-12 ? beta / norm : 0;
      feature.at<cv::Vec3d>(y, x) = cv::Vec3d(s * ch, s * sh, mx);
      rgb.at<cv::Vec3d>(y, x) = cv::Vec3d(linear[p[2]], linear[p[1]], linear[p[0]]);
    }
  }
  cv::Mat sum, sqsum, rgb_sum;
  cv::integral(feature, sum, sqsum, CV_64F, CV_64F);
  cv::integral(rgb, rgb_sum, CV_64F);
  auto box3 = [](const cv::Mat& m, int x0, int y0, int x1, int y1) {
    return m.at<cv::Vec3d>(y1, x1) - m.at<cv::Vec3d>(y0, x1) - m.at<cv::Vec3d>(y1, x0) +
           m.at<cv::Vec3d>(y0, x0);
  };
  QuadTree(roi, o, [&](int x0, int y0, int x1, int y1, bool forced, int /*side*/) {
    const int rx0 = x0 - roi.x, ry0 = y0 - roi.y, rx1 = x1 - roi.x, ry1 = y1 - roi.y;
    const double n = static_cast<double>((x1 - x0) * (y1 - y0));
    const cv::Vec3d s1 = box3(sum, rx0, ry0, rx1, ry1), s2 = box3(sqsum, rx0, ry0, rx1, ry1);
    double var = 0;
    for (int c = 0; c < 3; ++c) var += s2[c] / n - (s1[c] / n) * (s1[c] / n);
    if (var > o.max_color_variance && !forced) return false;
    ImageGaussian g = LeafGaussian(x0, y0, x1, y1, o.sigma_scale);
    const cv::Vec3d c = box3(rgb_sum, rx0, ry0, rx1, ry1) / n;
    g.color = Eigen::Vector3d(c[0], c[1], c[2]);
    out.push_back(g);
    return true;
  });
  return out;
}

}  // namespace stagecap
