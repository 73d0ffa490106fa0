#include "segmentation/segmenter.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include "core/options.h"
#include "segmentation/pose_prior.h"

namespace stagecap {
namespace {

double MsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

bool SegmenterOptions::Check() const {
  STAGECAP_CHECK_OPTION(features.Check());
  STAGECAP_CHECK_OPTION(graph_cut.Check());
  STAGECAP_CHECK_OPTION_GT(confident_prior, 0.0);
  STAGECAP_CHECK_OPTION_LT(confident_prior, 1.0);
  STAGECAP_CHECK_OPTION_GT(max_samples, 10);
  STAGECAP_CHECK_OPTION_GT(max_background_samples, 10);
  STAGECAP_CHECK_OPTION_GT(regularization, 0.0);
  STAGECAP_CHECK_OPTION_GT(background_regularization, 0.0);
  STAGECAP_CHECK_OPTION_GE(forget, 0.0);
  STAGECAP_CHECK_OPTION_LE(forget, 1.0);
  STAGECAP_CHECK_OPTION_GE(smoothness, 0.0);
  STAGECAP_CHECK_OPTION_GE(roi_margin_px, 0);
  STAGECAP_CHECK_OPTION_GE(max_roi_pixels, 0);
  STAGECAP_CHECK_OPTION_GE(working_pixels, 0);
  STAGECAP_CHECK_OPTION_GE(background_components, 1);
  STAGECAP_CHECK_OPTION_GT(solve_scale, 0.0);
  STAGECAP_CHECK_OPTION_GE(feature_blur_sigma_px, 0.0);
  STAGECAP_CHECK_OPTION_LE(solve_scale, 1.0);
  return true;
}

MaterialSegmenter::MaterialSegmenter(int num_labels, const SegmenterOptions& options)
    : num_labels_(num_labels),
      options_(options),
      models_(num_labels),
      previous_area_(num_labels, -1) {
  ThrowIfInvalid(options_, "SegmenterOptions");
}

void MaterialSegmenter::ResetModels() {
  models_.assign(num_labels_, AppearanceModel{});
  background_.clear();
  previous_area_.assign(num_labels_, -1);
}

void MaterialSegmenter::SetGraphCutOptions(const GraphCutOptions& options) {
  ThrowIfInvalid(options, "GraphCutOptions");
  options_.graph_cut = options;
}

SegmentationResult MaterialSegmenter::Segment(const cv::Mat& image,
                                              const std::vector<cv::Mat>& prior) {
  CV_Assert(static_cast<int>(prior.size()) == num_labels_);
  return Segment(image, PosePrior::FromFullMaps(prior));
}

namespace {

// Mean colour of the frame for the grey-world white balance: exact up to
// 640 x 640 pixels, above that over every k-th row and column (cost bounded
// whatever the sensor).
cv::Scalar FrameMean(const cv::Mat& image) {
  constexpr double kMaxPixels = 640.0 * 640.0;
  if (image.total() <= kMaxPixels) {
    // Integer sums a row at a time into per-column accumulators (a loop the
    // compiler vectorises), scaled as cv::mean scales (the same doubles):
    // 0.07 ms per VGA frame here against cv::mean's 0.17.
    const int n = image.cols * 3;
    thread_local std::vector<std::uint32_t> column;  // kept between frames: no allocation
    column.assign(n, 0);
    for (int y = 0; y < image.rows; ++y) {
      const std::uint8_t* row = image.ptr<std::uint8_t>(y);
      for (int i = 0; i < n; ++i) column[i] += row[i];
    }
    std::uint64_t sum[3] = {0, 0, 0};
    for (int i = 0; i < n; ++i) sum[i % 3] += column[i];
    const double scale = 1.0 / static_cast<double>(image.total());
    return cv::Scalar(sum[0] * scale, sum[1] * scale, sum[2] * scale);
  }
  const int k = static_cast<int>(std::ceil(std::sqrt(image.total() / kMaxPixels)));
  cv::Vec3d sum(0, 0, 0);
  int n = 0;
  for (int y = 0; y < image.rows; y += k) {
    const cv::Vec3b* row = image.ptr<cv::Vec3b>(y);
    for (int x = 0; x < image.cols; x += k, ++n) {
      for (int c = 0; c < 3; ++c) sum[c] += row[x][c];
    }
  }
  return cv::Scalar(sum[0] / n, sum[1] / n, sum[2] / n);
}

}  // namespace

namespace {

// A result solved on a resized ROI, back at the image's size: labels by
// nearest neighbour into `roi` (image pixels), background elsewhere; the
// areas in image pixels; the resizing time counted with the features.
SegmentationResult ToImage(SegmentationResult r, const cv::Size& image_size, const cv::Rect& roi,
                           double ms_resize) {
  const cv::Size solved = r.labels.size();
  cv::Mat labels = cv::Mat::zeros(image_size, CV_8U);
  cv::Mat labels_roi = labels(roi);  // resized in place (same size and type)
  cv::resize(r.labels, labels_roi, roi.size(), 0, 0, cv::INTER_NEAREST);
  r.labels = labels;
  const double area_scale = static_cast<double>(roi.area()) / std::max(1, solved.area());
  for (double& a : r.quality.area) a *= area_scale;
  if (!r.quality.area.empty())  // empty: nothing was solved
    r.quality.area[0] += static_cast<double>(image_size.area()) - roi.area();
  r.roi = roi;
  r.ms_features += ms_resize;
  return r;
}

}  // namespace

Camera SegmentationCamera(const Camera& camera, const SegmenterOptions& o) {
  const double pixels = static_cast<double>(camera.width) * camera.height;
  if (o.working_pixels <= 0 || o.solve_scale < 1.0 || pixels <= o.working_pixels) return camera;
  return ScaleCamera(camera, std::sqrt(o.working_pixels / pixels));
}

SegmentationResult MaterialSegmenter::SegmentWithSmallerPrior(const cv::Mat& image,
                                                              const PosePrior& pose_prior) {
  const SegmenterOptions& o = options_;
  const auto t0 = std::chrono::steady_clock::now();
  // Prior pixel centres: x_s = (x + 0.5) k - 0.5 (ScaleCamera), so the
  // prior's pixels [x0, x1) cover the image's [x0 / k, x1 / k).
  const double kx = static_cast<double>(pose_prior.image_size.width) / image.cols,
               ky = static_cast<double>(pose_prior.image_size.height) / image.rows;
  const cv::Rect roi = PriorRegionOfInterest(pose_prior, o.roi_margin_px);  // prior pixels
  if (roi.area() == 0) {
    SegmentationResult r;
    r.labels = cv::Mat::zeros(image.size(), CV_8U);
    return r;
  }
  const cv::Rect image_rect(0, 0, image.cols, image.rows);
  const int x0 = static_cast<int>(std::floor(roi.x / kx)),
            y0 = static_cast<int>(std::floor(roi.y / ky));
  const int x1 = static_cast<int>(std::ceil((roi.x + roi.width) / kx)),
            y1 = static_cast<int>(std::ceil((roi.y + roi.height) / ky));
  const cv::Rect roi_image = cv::Rect(x0, y0, x1 - x0, y1 - y0) & image_rect;
  cv::Mat small_image;
  cv::resize(image(roi_image), small_image, roi.size(), 0, 0, cv::INTER_AREA);
  // The prior over the ROI: views of its maps, no copy.
  PosePrior small_prior;
  small_prior.image_size = roi.size();
  const cv::Rect inside = pose_prior.roi & roi;
  small_prior.roi = inside - roi.tl();
  small_prior.h.resize(num_labels_);
  for (int l = 0; l < num_labels_; ++l)
    small_prior.h[l] =
        inside.area() > 0 ? pose_prior.h[l](inside - pose_prior.roi.tl()) : cv::Mat(0, 0, CV_32F);
  const double ms_resize = MsSince(t0);
  return ToImage(SegmentAtFullResolution(small_image, small_prior, image), image.size(), roi_image,
                 ms_resize);
}

SegmentationResult MaterialSegmenter::Segment(const cv::Mat& image, const PosePrior& pose_prior) {
  CV_Assert(image.type() == CV_8UC3 && pose_prior.num_labels() == num_labels_);
  if (pose_prior.image_size != image.size()) {
    // A prior rendered at a smaller scale (SegmentationCamera): same aspect.
    const double kx = static_cast<double>(pose_prior.image_size.width) / image.cols,
                 ky = static_cast<double>(pose_prior.image_size.height) / image.rows;
    CV_Assert(kx > 0 && kx < 1 && ky > 0 && ky < 1 && std::abs(kx - ky) < 0.02);
    return SegmentWithSmallerPrior(image, pose_prior);
  }
  const SegmenterOptions& o = options_;
  if (o.solve_scale >= 1.0) {
    const cv::Rect roi = PriorRegionOfInterest(pose_prior, o.roi_margin_px);
    // The scale the ROI is solved at: the working resolution's (a sensor
    // above working_pixels) and the ROI budget's (an actor near a camera).
    double f = 1.0;
    if (o.working_pixels > 0 && static_cast<double>(image.total()) > o.working_pixels)
      f = std::sqrt(static_cast<double>(o.working_pixels) / image.total());
    if (o.max_roi_pixels > 0 && f * f * roi.area() > o.max_roi_pixels)
      f = std::sqrt(static_cast<double>(o.max_roi_pixels) / roi.area());
    if (f >= 1.0 || roi.area() == 0) return SegmentAtFullResolution(image, pose_prior, image);
    // Solve the ROI at scale f, labels back by nearest neighbour: the cost
    // follows the budget, not the sensor.
    const auto t0 = std::chrono::steady_clock::now();
    const cv::Size small(std::max(1, static_cast<int>(std::lround(roi.width * f))),
                         std::max(1, static_cast<int>(std::lround(roi.height * f))));
    cv::Mat small_image;
    cv::resize(image(roi), small_image, small, 0, 0, cv::INTER_AREA);
    // The prior at scale f: its own maps resized (never the full-resolution
    // ROI's: 7 maps of a 1080p ROI are 11 MB) into maps of the small ROI,
    // H_0 = 1 where the prior's box does not reach.
    PosePrior small_prior;
    small_prior.image_size = small;
    small_prior.roi = cv::Rect(cv::Point(0, 0), small);
    small_prior.h.resize(num_labels_);
    const cv::Rect inside = pose_prior.roi & roi;  // image pixels
    const cv::Rect to(static_cast<int>(std::lround((inside.x - roi.x) * f)),
                      static_cast<int>(std::lround((inside.y - roi.y) * f)),
                      std::max(1, static_cast<int>(std::lround(inside.width * f))),
                      std::max(1, static_cast<int>(std::lround(inside.height * f))));
    const cv::Rect to_clipped = to & small_prior.roi;
    for (int l = 0; l < num_labels_; ++l) {
      small_prior.h[l] = cv::Mat(small, CV_32F, cv::Scalar(l == 0 ? 1.0f : 0.0f));
      if (inside.area() == 0 || to_clipped.area() == 0) continue;
      cv::Mat resized;
      cv::resize(pose_prior.h[l](inside - pose_prior.roi.tl()), resized, to.size(), 0, 0,
                 cv::INTER_AREA);
      resized(to_clipped - to.tl()).copyTo(small_prior.h[l](to_clipped));
    }
    const double ms_resize = MsSince(t0);
    return ToImage(SegmentAtFullResolution(small_image, small_prior, image), image.size(), roi,
                   ms_resize);
  }
  const std::vector<cv::Mat> prior = pose_prior.FullMaps();
  // Coarse: solve at solve_scale, labels back by nearest neighbour.
  const auto t0 = std::chrono::steady_clock::now();
  const double f = o.solve_scale;
  const cv::Size small(std::max(1, static_cast<int>(std::lround(image.cols * f))),
                       std::max(1, static_cast<int>(std::lround(image.rows * f))));
  cv::Mat small_image;
  cv::resize(image, small_image, small, 0, 0, cv::INTER_AREA);
  std::vector<cv::Mat> small_prior(prior.size());
  for (size_t l = 0; l < prior.size(); ++l)
    cv::resize(prior[l], small_prior[l], small, 0, 0, cv::INTER_AREA);
  const double ms_resize = MsSince(t0);
  SegmentationResult r =
      SegmentAtFullResolution(small_image, PosePrior::FromFullMaps(small_prior), small_image);
  cv::Mat labels;
  cv::resize(r.labels, labels, image.size(), 0, 0, cv::INTER_NEAREST);
  r.labels = labels;
  const double area_scale = static_cast<double>(image.total()) / small_image.total();
  for (double& a : r.quality.area) a *= area_scale;
  r.roi = cv::Rect(static_cast<int>(r.roi.x / f), static_cast<int>(r.roi.y / f),
                   static_cast<int>(r.roi.width / f), static_cast<int>(r.roi.height / f)) &
          cv::Rect(0, 0, image.cols, image.rows);
  r.ms_features += ms_resize;
  return r;
}

namespace {

// Median of the relative-brightness values V = max(b, g, r) + 1 (integers in
// 1..256) by their histogram: the element nth_element would put at n / 2.
float MedianOfBrightness(const std::vector<float>& v) {
  std::array<int, 258> hist{};
  for (float x : v) ++hist[static_cast<int>(x)];
  const size_t target = v.size() / 2;
  size_t seen = 0;
  for (int i = 0; i < 258; ++i) {
    seen += hist[i];
    if (seen > target) return static_cast<float>(i);
  }
  return 1.0f;
}

// q[t] = |U d_t|^2 = d_t^T A d_t over a chunk of n pixels, d in D planes
// (plane c at d + c * stride), U the D x D upper Cholesky factor of the
// symmetric positive definite A (A = U^T U, row-major): D (D + 1) / 2 + D
// multiply-adds per pixel instead of the quadratic form's D (D + 1), in
// loops over t the compiler vectorises.
// Cloned for AVX2 + FMA where the CPU has them (chosen at load time), SSE2
// otherwise: the distance loops are most of the appearance stage (16 % less
// appearance time here). GCC only (Clang spells the clones differently).
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define STAGECAP_SIMD_CLONES __attribute__((target_clones("arch=x86-64-v3", "default")))
#else
#define STAGECAP_SIMD_CLONES
#endif
STAGECAP_SIMD_CLONES void WhitenedNorm2(const float* d, int stride, int D, const float* U, int n,
                                        float* q, float* row) {
  std::fill(q, q + n, 0.0f);
  for (int i = 0; i < D; ++i) {
    const float* di = d + i * stride;
    const float uii = U[i * D + i];
    for (int t = 0; t < n; ++t) row[t] = uii * di[t];
    for (int j = i + 1; j < D; ++j) {
      const float* dj = d + j * stride;
      const float uij = U[i * D + j];
      for (int t = 0; t < n; ++t) row[t] += uij * dj[t];
    }
    for (int t = 0; t < n; ++t) q[t] += row[t] * row[t];
  }
}

// q[t] = |U (f_t - mu)|^2 for D known at compile time, 8 pixels at a time
// with every centred feature of the block in a register: each multiply-add
// of U d reads one factor entry instead of loading and storing a row of
// partial sums (WhitenedNorm2's layout), 2x faster here. The same operations
// in the same order per pixel as WhitenedNorm2 (the same floats, FMA where
// the clone has it for both). Inlined into the cloned callers below, so it
// takes their instruction set.
using Float8 = float __attribute__((vector_size(32)));
template <int D>
[[gnu::always_inline]] inline void BlockedWhitenedNorm2(const float* f, int stride, const float* mu,
                                                        const float* U, int n, float* q) {
  int t = 0;
  for (; t + 8 <= n; t += 8) {
    Float8 d[D];
    for (int c = 0; c < D; ++c) {
      Float8 v;
      __builtin_memcpy(&v, f + static_cast<size_t>(c) * stride + t, sizeof(v));
      d[c] = v - mu[c];
    }
    Float8 acc = {};
    for (int i = 0; i < D; ++i) {
      Float8 row = U[i * D + i] * d[i];
      for (int j = i + 1; j < D; ++j) row += U[i * D + j] * d[j];
      acc += row * row;
    }
    __builtin_memcpy(q + t, &acc, sizeof(acc));
  }
  for (; t < n; ++t) {  // the last pixels, the same operations one at a time
    float d[D];
    for (int c = 0; c < D; ++c) d[c] = f[static_cast<size_t>(c) * stride + t] - mu[c];
    float acc = 0.0f;
    for (int i = 0; i < D; ++i) {
      float row = U[i * D + i] * d[i];
      for (int j = i + 1; j < D; ++j) row += U[i * D + j] * d[j];
      acc += row * row;
    }
    q[t] = acc;
  }
}

// BlockedWhitenedNorm2 for the dimensions the segmenter has (4: the
// materials; 4 + materials: the background's augmented features); false
// for any other D (the caller takes the general path).
[[gnu::always_inline]] inline bool BlockedWhitenedNorm2For(const float* f, int stride, int D,
                                                           const float* mu, const float* U, int n,
                                                           float* q) {
  switch (D) {
#define STAGECAP_BLOCKED_CASE(K)                     \
  case K:                                            \
    BlockedWhitenedNorm2<K>(f, stride, mu, U, n, q); \
    return true;
    STAGECAP_BLOCKED_CASE(4)
    STAGECAP_BLOCKED_CASE(5)
    STAGECAP_BLOCKED_CASE(6)
    STAGECAP_BLOCKED_CASE(7)
    STAGECAP_BLOCKED_CASE(8)
    STAGECAP_BLOCKED_CASE(9)
    STAGECAP_BLOCKED_CASE(10)
    STAGECAP_BLOCKED_CASE(11)
    STAGECAP_BLOCKED_CASE(12)
#undef STAGECAP_BLOCKED_CASE
    default:
      return false;
  }
}

// out[t] = sqrt(|U (f_t - mu)|^2) over a chunk of n pixels of D feature
// planes (plane c at f + c * stride): centring, WhitenedNorm2 and the root
// in one cloned function (the centring and the roots are vectorised too).
// scratch: D * kChunk + 2 * kChunk floats.
STAGECAP_SIMD_CLONES void WhitenedDistance(const float* f, int stride, int D, const float* mu,
                                           const float* U, int n, float* out, float* scratch,
                                           int chunk) {
  float* centred = scratch;
  float* q = scratch + static_cast<size_t>(D) * chunk;
  float* row = q + chunk;
  if (!BlockedWhitenedNorm2For(f, stride, D, mu, U, n, q)) {
    for (int c = 0; c < D; ++c) {
      const float* fc = f + static_cast<size_t>(c) * stride;
      float* d = centred + static_cast<size_t>(c) * chunk;
      const float m = mu[c];
      for (int t = 0; t < n; ++t) d[t] = fc[t] - m;
    }
    WhitenedNorm2(centred, chunk, D, U, n, q, row);
  }
  for (int t = 0; t < n; ++t) out[t] = std::sqrt(std::max(0.0f, q[t]));
}

// The smallest of K whitened squared distances (best[t]), same layout.
STAGECAP_SIMD_CLONES void SmallestWhitenedNorm2(const float* f, int stride, int D, int K,
                                                const float* means, const float* const* factors,
                                                int n, float* best, float* scratch, int chunk) {
  float* centred = scratch;
  float* q = scratch + static_cast<size_t>(D) * chunk;
  float* row = q + chunk;
  for (int t = 0; t < n; ++t) best[t] = std::numeric_limits<float>::infinity();
  for (int k = 0; k < K; ++k) {
    if (!BlockedWhitenedNorm2For(f, stride, D, means + k * D, factors[k], n, q)) {
      for (int c = 0; c < D; ++c) {
        const float* fc = f + static_cast<size_t>(c) * stride;
        float* d = centred + static_cast<size_t>(c) * chunk;
        const float m = means[k * D + c];
        for (int t = 0; t < n; ++t) d[t] = fc[t] - m;
      }
      WhitenedNorm2(centred, chunk, D, factors[k], n, q, row);
    }
    for (int t = 0; t < n; ++t) best[t] = std::min(best[t], q[t]);
  }
}

// The upper Cholesky factor of a model's inverse covariance (float, row-major).
std::vector<float> UpperFactor(const Eigen::MatrixXd& inv_cov) {
  const int D = static_cast<int>(inv_cov.rows());
  Eigen::LLT<Eigen::MatrixXd> llt(inv_cov);
  Eigen::MatrixXd u = Eigen::MatrixXd::Zero(D, D);
  if (llt.info() == Eigen::Success) {
    u = llt.matrixU();
  } else {
    // Not positive definite in double: the nearest matrix that is (its
    // eigenvalues clamped above 0), factored again. WhitenedNorm2 reads the
    // upper triangle only, so the factor must be triangular.
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(inv_cov);
    const double floor = std::max(1e-12, 1e-9 * es.eigenvalues().cwiseAbs().maxCoeff());
    const Eigen::MatrixXd clamped = es.eigenvectors() *
                                    es.eigenvalues().cwiseMax(floor).asDiagonal() *
                                    es.eigenvectors().transpose();
    Eigen::LLT<Eigen::MatrixXd> again(clamped);
    if (again.info() == Eigen::Success) u = again.matrixU();
    // else: u stays 0 (every distance 0: the model gives no evidence)
  }
  std::vector<float> out(static_cast<size_t>(D) * D);
  for (int i = 0; i < D; ++i)
    for (int j = 0; j < D; ++j) out[i * D + j] = static_cast<float>(u(i, j));
  return out;
}

constexpr int kChunk = 512;  // pixels per block of the distance loops (stays in L1)

// cv::boundingRect(map > 0) of a CV_32F map without building the mask: the
// box of its positive pixels (empty: none).
cv::Rect PositiveBox(const cv::Mat& map) {
  int x0 = map.cols, x1 = -1, y0 = -1, y1 = -1;
  for (int y = 0; y < map.rows; ++y) {
    const float* row = map.ptr<float>(y);
    // Most rows of a small part's map hold no positive value: one pass the
    // compiler vectorises tells, before the scans from either end.
    int any = 0;
    for (int x = 0; x < map.cols; ++x) any |= row[x] > 0.0f;
    if (!any) continue;
    int first = 0;
    while (first < map.cols && !(row[first] > 0.0f)) ++first;
    if (first == map.cols) continue;
    int last = map.cols - 1;
    while (!(row[last] > 0.0f)) --last;
    if (y0 < 0) y0 = y;
    y1 = y;
    x0 = std::min(x0, first);
    x1 = std::max(x1, last);
  }
  if (y0 < 0) return {};
  return cv::Rect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
}

}  // namespace

SegmentationResult MaterialSegmenter::SegmentAtFullResolution(const cv::Mat& image,
                                                              const PosePrior& prior,
                                                              const cv::Mat& frame) {
  const SegmenterOptions& o = options_;
  SegmentationResult result;
  const int L = num_labels_;
  auto t0 = std::chrono::steady_clock::now();
  // Region of interest: any foreground probability, plus a margin.
  const cv::Rect roi = PriorRegionOfInterest(prior, o.roi_margin_px);
  result.labels = cv::Mat::zeros(image.size(), CV_8U);
  if (roi.area() == 0) return result;
  // Features from a lightly denoised copy (sensor noise makes hue random in
  // dark pixels); the smoothness term keeps the raw image's edges.
  cv::Mat img = image(roi);
  if (o.white_balance && !o.rgb_features) {
    // Grey world over the whole frame (von Kries): a global change of the
    // light's colour scales the channels, which this undoes.
    const cv::Scalar m = FrameMean(frame);
    const double grey = (m[0] + m[1] + m[2]) / 3;
    cv::Scalar gain;
    for (int c = 0; c < 3; ++c) gain[c] = grey / std::max(1.0, m[c]);
    cv::Mat balanced;
    cv::multiply(img, gain, balanced);
    img = balanced;
  }
  if (o.feature_blur_sigma_px > 0) {
    cv::Mat blurred;
    cv::GaussianBlur(img, blurred, cv::Size(0, 0), o.feature_blur_sigma_px);
    img = blurred;
  }
  const cv::Mat raw = image(roi);
  const int W = roi.width, H = roi.height, N = W * H;
  // Feature planes (4 x N, plane c at c * N): Phi and, fourth, the brightness
  // relative to the ROI's median, w log(V / median V). Invariant to a global
  // change of light level; it separates achromatic materials (white shoes,
  // dark hair) that Phi maps to the same point.
  std::vector<float>& fp = feature_planes_;
  fp.resize(static_cast<size_t>(4) * N);
  {
    std::vector<float>& v = brightness_;
    v.resize(N);
    for (int y = 0; y < H; ++y) {
      const cv::Vec3b* p = img.ptr<cv::Vec3b>(y);
      for (int x = 0; x < W; ++x)
        v[y * W + x] = static_cast<float>(std::max({p[x][0], p[x][1], p[x][2]}) + 1);
    }
    const float median = MedianOfBrightness(v);
    const float w = static_cast<float>(o.relative_brightness_weight);
    // V takes 256 values: w log(V / median) from a table (the same floats).
    std::array<float, 258> relative{};
    for (int i = 1; i < 258; ++i) relative[i] = w * std::log(static_cast<float>(i) / median);
    if (o.rgb_features) {
      cv::Mat rgb;
      img.convertTo(rgb, CV_32FC3, 1.0 / 255);
      for (int y = 0; y < H; ++y) {
        const cv::Vec3f* c = rgb.ptr<cv::Vec3f>(y);
        for (int x = 0; x < W; ++x)
          for (int k = 0; k < 3; ++k) fp[static_cast<size_t>(k) * N + y * W + x] = c[x][k];
      }
    } else {  // Phi straight into its planes
      ComputeFeaturePlanes(img, o.features, fp.data(), N);
    }
    for (int p = 0; p < N; ++p) fp[3 * static_cast<size_t>(N) + p] = relative[static_cast<int>(v[p])];
  }
  result.ms_features = MsSince(t0);

  // Appearance models of the materials from the confident prior.
  t0 = std::chrono::steady_clock::now();
  // H_0 = 1 where the prior's box ends; views of the prior's maps (read only) inside it.
  const std::vector<cv::Mat> h = prior.MapsOver(roi);
  // Materials are impossible far from where the prior puts them (support
  // dilated by the ROI margin). A pixel outside every material's support is
  // background whatever its appearance: the distances, the data costs and
  // the cut are computed only on each row's span of open pixels (about half
  // the ROI's pixels for a standing actor).
  std::vector<cv::Mat>& support = support_;
  support.resize(L);
  cv::Mat open = cv::Mat::zeros(H, W, CV_8U);
  // Per label the box of its nonzero prior and that of its support (empty:
  // none), ROI pixels: the per-label passes run only there (a hand's box is
  // a few percent of the ROI).
  std::vector<cv::Rect> label_box(L), support_box(L, cv::Rect(0, 0, W, H));
  for (int l = 1; l < L; ++l) label_box[l] = PositiveBox(h[l]);
  if (o.use_prior) {
    const int r = o.roi_margin_px;
    const cv::Mat kernel =
        cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1));
    const cv::Rect all(0, 0, W, H);
    for (int l = 1; l < L; ++l) {
      support[l] = cv::Mat::zeros(H, W, CV_8U);
      support_box[l] = cv::Rect();
      if (label_box[l].area() == 0) continue;
      // The dilation of the box grown by the margin (zero beyond it).
      const cv::Rect grown = cv::Rect(label_box[l].x - r, label_box[l].y - r,
                                      label_box[l].width + 2 * r, label_box[l].height + 2 * r) &
                             all;
      cv::Mat dilated;
      cv::dilate(h[l](grown) > 0.0f, dilated, kernel, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT,
                 cv::Scalar(0));
      dilated.copyTo(support[l](grown));
      support_box[l] = grown;
      open(grown) |= dilated;
    }
  } else {
    open.setTo(1);
  }
  std::vector<int>& span_begin = span_begin_;
  std::vector<int>& span_end = span_end_;  // open pixels of row y: [span_begin[y], span_end[y])
  span_begin.assign(H, 0);
  span_end.assign(H, 0);
  for (int y = 0; y < H; ++y) {
    const std::uint8_t* op = open.ptr<std::uint8_t>(y);
    int x0 = 0, x1 = W;
    while (x0 < W && !op[x0]) ++x0;
    while (x1 > x0 && !op[x1 - 1]) --x1;
    span_begin[y] = x0;
    span_end[y] = x1;
    result.open_pixels += x1 - x0;
  }
  // Calls f(p0, n) on runs of at most kChunk open-span pixels.
  auto for_each_run = [&](const std::function<void(int, int)>& f) {
    for (int y = 0; y < H; ++y) {
      for (int x = span_begin[y]; x < span_end[y]; x += kChunk)
        f(y * W + x, std::min(kChunk, span_end[y] - x));
    }
  };
  // The pixels (ROI indices) whose features sample label l's model.
  auto collect = [&](int l) -> const std::vector<int>& {
    // X_l = {x : H_l(x) > t}; small parts (hands, head) rarely reach t with a
    // noisy prior, so t drops to 70% of the label's peak probability there.
    // Where H_l > 0 (a material's box; the background's is the ROI).
    std::vector<int>& pix = sample_pixels_;
    pix.clear();
    const cv::Rect box = l == 0 ? cv::Rect(0, 0, W, H) : label_box[l];
    float peak_f = 0.0f;  // cv::minMaxLoc's maximum (0 for an empty box) without the locations
    for (int y = box.y; y < box.y + box.height; ++y) {
      const float* hp = h[l].ptr<float>(y);
      float m = peak_f;
      for (int x = box.x; x < box.x + box.width; ++x) m = std::max(m, hp[x]);
      peak_f = m;
    }
    const double peak = peak_f;
    const float t = static_cast<float>(std::min(o.confident_prior, 0.7 * peak));
    if (peak <= 0.05) return pix;
    // Every step-th pixel of X_l in raster order: counted first (a loop
    // the compiler vectorises; the background's X is most of the ROI),
    // then taken.
    size_t count = 0;
    for (int y = box.y; y < box.y + box.height; ++y) {
      const float* hp = h[l].ptr<float>(y);
      for (int x = box.x; x < box.x + box.width; ++x) count += hp[x] > t;
    }
    const int max_samples = l == 0 ? o.max_background_samples : o.max_samples;
    const size_t step = std::max<size_t>(1, count / max_samples);
    size_t seen = 0;
    for (int y = box.y; y < box.y + box.height; ++y) {
      const float* hp = h[l].ptr<float>(y);
      for (int x = box.x; x < box.x + box.width; ++x) {
        if (!(hp[x] > t)) continue;
        if (seen++ % step == 0) pix.push_back(y * W + x);
      }
    }
    return pix;
  };
  for (int l = 1; l < L; ++l) {
    if (!o.refit_models && models_[l].valid()) continue;
    const std::vector<int>& pix = collect(l);
    Eigen::MatrixXd s(pix.size(), 4);
    for (size_t i = 0; i < pix.size(); ++i) {
      for (int c = 0; c < 4; ++c) s(i, c) = fp[static_cast<size_t>(c) * N + pix[i]];
    }
    if (s.rows() >= 12) {
      const Eigen::VectorXd* start = models_[l].valid() ? &models_[l].mean : nullptr;
      models_[l] = BlendAppearance(models_[l], FitAppearance(s, o.regularization, start), o.forget,
                                   o.regularization);
    }
  }
  // Per-pixel material distances (planes, dist[l * N + p]), in chunks of
  // pixels: d = Phi - mu, q = d^T C^-1 d = |U d|^2, Ea = sqrt(q).
  std::vector<float>& dist = distances_;
  dist.assign(static_cast<size_t>(L) * N, static_cast<float>(o.appearance_cap));
  std::vector<float> scratch(static_cast<size_t>(kChunk) * (4 + L + 2));
  std::vector<std::vector<float>> factor(L);  // U of each material model
  for (int l = 1; l < L; ++l) {
    if (!models_[l].valid()) continue;
    factor[l] = UpperFactor(models_[l].inv_cov);
    float mu[4];
    for (int i = 0; i < 4; ++i) mu[i] = static_cast<float>(models_[l].mean(i));
    for_each_run([&](int p0, int n) {
      WhitenedDistance(&fp[p0], N, 4, mu, factor[l].data(), n,
                       &dist[static_cast<size_t>(l) * N + p0], scratch.data(), kChunk);
    });
  }
  const int bg_dims = 4 + (L - 1);
  const float cap = static_cast<float>(o.appearance_cap);
  if (o.refit_models || background_.empty()) {
    // The augmented features Phi_BG of the samples: Phi and each material's
    // capped distance, normalised (dist where the pixel is on the open
    // spans, computed here for the rest, a chunk of samples at a time).
    const std::vector<int>& pix = collect(0);
    const int n_bg = static_cast<int>(pix.size());
    Eigen::MatrixXd s(n_bg, bg_dims);
    std::vector<float> gathered(static_cast<size_t>(4) * kChunk), d_out(kChunk);
    for (int i0 = 0; i0 < n_bg; i0 += kChunk) {
      const int n = std::min(kChunk, n_bg - i0);
      for (int c = 0; c < 4; ++c) {
        for (int t = 0; t < n; ++t) {
          const float f = fp[static_cast<size_t>(c) * N + pix[i0 + t]];
          gathered[static_cast<size_t>(c) * kChunk + t] = f;
          s(i0 + t, c) = f;
        }
      }
      for (int l = 1; l < L; ++l) {
        if (models_[l].valid()) {
          float mu[4];
          for (int i = 0; i < 4; ++i) mu[i] = static_cast<float>(models_[l].mean(i));
          WhitenedDistance(gathered.data(), kChunk, 4, mu, factor[l].data(), n, d_out.data(),
                           scratch.data(), kChunk);
        }
        for (int t = 0; t < n; ++t) {
          const int p = pix[i0 + t], x = p % W, y = p / W;
          const bool in_span = x >= span_begin[y] && x < span_end[y];
          const float d = in_span ? dist[static_cast<size_t>(l) * N + p]
                          : models_[l].valid() ? d_out[t]
                                               : cap;
          s(i0 + t, 3 + l) = std::min(d, cap) / cap;
        }
      }
    }
    if (s.rows() >= 12) {
      const double r = o.background_regularization;
      // The single model is a summary (its mean; the mixture's components
      // carry the geometric medians the distances use).
      models_[0] =
          BlendAppearance(models_[0], FitAppearance(s, r, nullptr, /*median=*/false), o.forget, r);
      background_ = BlendMixture(
          background_, FitMixture(s, o.background_components, background_, r), o.forget, r);
    }
  }
  if (!background_.empty()) {
    // Ea_0 = min_k sqrt((phi_bg - mean_k)^T C_k^-1 (phi_bg - mean_k)).
    const int K = static_cast<int>(background_.size()), D = bg_dims;
    scratch.resize(static_cast<size_t>(kChunk) * (D + 2));
    std::vector<float> best(kChunk), phi(static_cast<size_t>(kChunk) * D);
    std::vector<std::vector<float>> bg_factor(K);
    std::vector<const float*> bg_factors(K);
    std::vector<float> means(static_cast<size_t>(K) * D);
    for (int k = 0; k < K; ++k) {
      bg_factor[k] = UpperFactor(background_[k].inv_cov);
      bg_factors[k] = bg_factor[k].data();
      for (int i = 0; i < D; ++i) means[k * D + i] = static_cast<float>(background_[k].mean(i));
    }
    for_each_run([&](int p0, int n) {
      for (int i = 0; i < 4; ++i)
        std::copy_n(&fp[static_cast<size_t>(i) * N + p0], n, &phi[static_cast<size_t>(i) * kChunk]);
      for (int l = 1; l < L; ++l) {
        const float* dl = &dist[static_cast<size_t>(l) * N + p0];
        float* out = &phi[static_cast<size_t>(3 + l) * kChunk];
        for (int t = 0; t < n; ++t) out[t] = std::min(dl[t], cap) / cap;
      }
      SmallestWhitenedNorm2(phi.data(), kChunk, D, K, means.data(), bg_factors.data(), n,
                            best.data(), scratch.data(), kChunk);
      float* out = &dist[p0];
      for (int t = 0; t < n; ++t) out[t] = std::sqrt(std::max(0.0f, best[t]));
    });
  }
  result.ms_appearance = MsSince(t0);

  // Energy: data Ep x Ea, contrast-sensitive Potts.
  t0 = std::chrono::steady_clock::now();
  // The buffers of the last call are rewritten in place (every element is
  // written below: no zeroing, no allocation once they have grown).
  GridEnergy& E = energy_;
  E.width = W;
  E.height = H;
  E.num_labels = L;
  E.data.resize(static_cast<size_t>(N) * L);
  const float prior_floor = static_cast<float>(o.prior_floor),
              appearance_floor = static_cast<float>(o.appearance_floor);
  // Outside the open spans only the background is possible (cost 0: the
  // energy counts the open pixels).
  for (int p = 0; p < N; ++p) {
    float* dp = &E.data[static_cast<size_t>(p) * L];
    dp[0] = 0.0f;
    std::fill(dp + 1, dp + L, kForbiddenCost);
  }
  for (int l = 0; l < L; ++l) {
    const float* dl = &dist[static_cast<size_t>(l) * N];
    const cv::Rect& b = support_box[l];  // outside it the label stays forbidden
    for (int y = b.y; y < b.y + b.height; ++y) {
      const float* hp = h[l].ptr<float>(y);
      const std::uint8_t* sp = l > 0 && o.use_prior ? support[l].ptr<std::uint8_t>(y) : nullptr;
      const int x0 = std::max(span_begin[y], b.x), x1 = std::min(span_end[y], b.x + b.width);
      for (int x = x0; x < x1; ++x) {
        const int p = y * W + x;
        const float ep = o.use_prior ? 1.0f - hp[x] + prior_floor : 1.0f;
        const float ea = std::min(dl[p] + appearance_floor, cap);
        E.data[static_cast<size_t>(p) * L + l] = sp == nullptr || sp[x] ? ep * ea : kForbiddenCost;
      }
    }
  }
  // Outside the open spans only the background: the cut need not read them.
  E.span_begin = span_begin;
  E.span_end = span_end;
  // Contrast: squared colour differences of the 8-bit neighbours (exact
  // integers, summed as integers), sigma^2 their mean.
  E.horizontal.resize(static_cast<size_t>(H) * std::max(0, W - 1));
  E.vertical.resize(static_cast<size_t>(std::max(0, H - 1)) * W);
  std::int64_t sum2_int = 0;
  for (int y = 0; y < H; ++y) {
    const std::uint8_t* r0 = raw.ptr<std::uint8_t>(y);
    float* hz = W > 1 ? &E.horizontal[static_cast<size_t>(y) * (W - 1)] : nullptr;
    std::int32_t row_sum = 0;  // at most 3 x 255^2 x 2W: fits
    for (int x = 0; x + 1 < W; ++x) {
      const int d0 = r0[3 * x] - r0[3 * x + 3], d1 = r0[3 * x + 1] - r0[3 * x + 4],
                d2 = r0[3 * x + 2] - r0[3 * x + 5];
      const int d = d0 * d0 + d1 * d1 + d2 * d2;
      hz[x] = static_cast<float>(d);
      row_sum += d;
    }
    if (y + 1 < H) {
      const std::uint8_t* r1 = raw.ptr<std::uint8_t>(y + 1);
      float* vt = &E.vertical[static_cast<size_t>(y) * W];
      for (int x = 0; x < W; ++x) {
        const int d0 = r0[3 * x] - r1[3 * x], d1 = r0[3 * x + 1] - r1[3 * x + 1],
                  d2 = r0[3 * x + 2] - r1[3 * x + 2];
        const int d = d0 * d0 + d1 * d1 + d2 * d2;
        vt[x] = static_cast<float>(d);
        row_sum += d;
      }
    }
    sum2_int += row_sum;
  }
  const double sum2 = static_cast<double>(sum2_int);  // the same value the doubles summed
  const size_t count = E.horizontal.size() + E.vertical.size();
  const float inv2s2 =
      static_cast<float>(1.0 / (2.0 * std::max(1e-6, sum2 / std::max<size_t>(1, count))));
  const float lambda = static_cast<float>(o.smoothness);
  // lambda exp(-d2 / 2 sigma^2) with OpenCV's vectorised exp (2 per pixel).
  for (std::vector<float>* weights : {&E.horizontal, &E.vertical}) {
    if (weights->empty()) continue;
    cv::Mat w(1, static_cast<int>(weights->size()), CV_32F, weights->data());
    w *= -inv2s2;
    cv::exp(w, w);
    w *= lambda;
  }
  result.roi = roi;
  if (o.keep_costs) {
    for (int l = 0; l < L; ++l) {
      cv::Mat c(H, W, CV_32F);
      for (int p = 0; p < N; ++p)
        c.at<float>(p / W, p % W) = E.data[static_cast<size_t>(p) * L + l];
      result.data_cost.push_back(c);
      result.appearance_distance.push_back(
          cv::Mat(H, W, CV_32F, &dist[static_cast<size_t>(l) * N]).clone());
    }
  }
  GraphCutOptions gco = o.graph_cut;
  gco.skip_label.assign(L, false);
  for (int l = 1; l < L; ++l) gco.skip_label[l] = !models_[l].valid();  // nothing to expand
  const GraphCutResult gc = MinimizeGridEnergy(E, gco);
  cv::Mat roi_labels(H, W, CV_8U, const_cast<std::uint8_t*>(gc.labels.data()));
  roi_labels.copyTo(result.labels(roi));
  result.free_pixels = gc.free_pixels;
  result.ms_graph_cut = MsSince(t0);

  // Quality signals.
  SegmentationQuality& qs = result.quality;
  {
    std::array<int, 256> count{};  // labels are bytes
    for (int p = 0; p < N; ++p) ++count[gc.labels[p]];
    qs.area.assign(L, 0);
    for (int l = 0; l < L; ++l) qs.area[l] = count[l];
  }
  qs.area[0] += image.total() - N;
  qs.area_change.assign(L, 0);
  for (int l = 0; l < L; ++l) {
    if (previous_area_[l] >= 0)
      qs.area_change[l] =
          std::abs(qs.area[l] - previous_area_[l]) / std::max(1.0, previous_area_[l]);
    previous_area_[l] = qs.area[l];
  }
  int inter = 0, uni = 0;
  for (int y = 0; y < H; ++y) {
    const float* h0 = h[0].ptr<float>(y);
    const std::uint8_t* lab = &gc.labels[static_cast<size_t>(y) * W];
    int row_inter = 0, row_uni = 0;  // branch-free: the compiler vectorises the row
    for (int x = 0; x < W; ++x) {
      const int seg = lab[x] != 0, pri = h0[x] < 0.5f;
      row_inter += seg & pri;
      row_uni += seg | pri;
    }
    inter += row_inter;
    uni += row_uni;
  }
  qs.prior_iou = uni > 0 ? static_cast<double>(inter) / uni : 1.0;
  qs.energy_per_pixel = gc.energy / N;
  return result;
}

}  // namespace stagecap
