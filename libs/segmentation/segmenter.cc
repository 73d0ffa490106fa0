#include "segmentation/segmenter.h"

#include <chrono>
#include <cmath>
#include <functional>
#include <limits>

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
  STAGECAP_CHECK_OPTION_GT(regularization, 0.0);
  STAGECAP_CHECK_OPTION_GT(background_regularization, 0.0);
  STAGECAP_CHECK_OPTION_GE(forget, 0.0);
  STAGECAP_CHECK_OPTION_LE(forget, 1.0);
  STAGECAP_CHECK_OPTION_GE(smoothness, 0.0);
  STAGECAP_CHECK_OPTION_GE(roi_margin_px, 0);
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

SegmentationResult MaterialSegmenter::Segment(const cv::Mat& image,
                                              const std::vector<cv::Mat>& prior) {
  CV_Assert(image.type() == CV_8UC3 && static_cast<int>(prior.size()) == num_labels_);
  if (options_.solve_scale >= 1.0) return SegmentAtFullResolution(image, prior);
  // Coarse: solve at solve_scale, labels back by nearest neighbour.
  const auto t0 = std::chrono::steady_clock::now();
  const double f = options_.solve_scale;
  const cv::Size small(std::max(1, static_cast<int>(std::lround(image.cols * f))),
                       std::max(1, static_cast<int>(std::lround(image.rows * f))));
  cv::Mat small_image;
  cv::resize(image, small_image, small, 0, 0, cv::INTER_AREA);
  std::vector<cv::Mat> small_prior(prior.size());
  for (size_t l = 0; l < prior.size(); ++l)
    cv::resize(prior[l], small_prior[l], small, 0, 0, cv::INTER_AREA);
  const double ms_resize = MsSince(t0);
  SegmentationResult r = SegmentAtFullResolution(small_image, small_prior);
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

SegmentationResult MaterialSegmenter::SegmentAtFullResolution(const cv::Mat& image,
                                                              const std::vector<cv::Mat>& prior) {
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
    const cv::Scalar m = cv::mean(image);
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
  cv::Mat colour_features;
  if (o.rgb_features) {
    img.convertTo(colour_features, CV_32FC3, 1.0 / 255);
  } else {
    colour_features = ComputeFeatures(img, o.features);
  }
  // Fourth channel: brightness relative to the ROI's median, w log(V / median V).
  // Invariant to a global change of light level; it separates achromatic
  // materials (white shoes, dark hair) that Phi maps to the same point.
  cv::Mat features(img.size(), CV_32FC4, cv::Scalar::all(0));
  {
    cv::Mat v(img.size(), CV_32F);
    for (int y = 0; y < img.rows; ++y) {
      const cv::Vec3b* p = img.ptr<cv::Vec3b>(y);
      float* vp = v.ptr<float>(y);
      for (int x = 0; x < img.cols; ++x)
        vp[x] = static_cast<float>(std::max({p[x][0], p[x][1], p[x][2]}) + 1);
    }
    std::vector<float> values(v.begin<float>(), v.end<float>());
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    const float median = values[values.size() / 2];
    const float w = static_cast<float>(o.relative_brightness_weight);
    for (int y = 0; y < img.rows; ++y) {
      const cv::Vec3f* c = colour_features.ptr<cv::Vec3f>(y);
      const float* vp = v.ptr<float>(y);
      cv::Vec4f* f = features.ptr<cv::Vec4f>(y);
      for (int x = 0; x < img.cols; ++x)
        f[x] = cv::Vec4f(c[x][0], c[x][1], c[x][2], w * std::log(vp[x] / median));
    }
  }
  result.ms_features = MsSince(t0);

  // Appearance models of the materials from the confident prior.
  t0 = std::chrono::steady_clock::now();
  const int W = roi.width, H = roi.height, N = W * H;
  std::vector<cv::Mat> h(L);
  for (int l = 0; l < L; ++l) h[l] = prior[l](roi);
  auto collect = [&](int l, int dims,
                     const std::function<void(int, int, Eigen::RowVectorXd&)>& fill) {
    // X_l = {x : H_l(x) > t}; small parts (hands, head) rarely reach t with a
    // noisy prior, so t drops to 70% of the label's peak probability there.
    double peak = 0;
    cv::minMaxLoc(h[l], nullptr, &peak);
    const float t = static_cast<float>(std::min(o.confident_prior, 0.7 * peak));
    std::vector<std::pair<int, int>> pix;
    if (peak <= 0.05) return Eigen::MatrixXd(0, dims);
    for (int y = 0; y < H; ++y) {
      const float* hp = h[l].ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        if (hp[x] > t) pix.emplace_back(x, y);
      }
    }
    const size_t step = std::max<size_t>(1, pix.size() / o.max_samples);
    Eigen::MatrixXd samples((pix.size() + step - 1) / step, dims);
    int r = 0;
    Eigen::RowVectorXd row(dims);
    for (size_t i = 0; i < pix.size(); i += step) {
      fill(pix[i].first, pix[i].second, row);
      samples.row(r++) = row;
    }
    return Eigen::MatrixXd(samples.topRows(r));
  };
  for (int l = 1; l < L; ++l) {
    if (!o.refit_models && models_[l].valid()) continue;
    const Eigen::MatrixXd s = collect(l, 4, [&](int x, int y, Eigen::RowVectorXd& row) {
      const cv::Vec4f f = features.at<cv::Vec4f>(y, x);
      row << f[0], f[1], f[2], f[3];
    });
    if (s.rows() >= 12) {
      models_[l] = BlendAppearance(models_[l], FitAppearance(s, o.regularization), o.forget,
                                   o.regularization);
    }
  }
  // Per-pixel material distances, then the background model in the augmented space.
  std::vector<cv::Mat> dist(L);
  for (int l = 1; l < L; ++l) {
    dist[l] = cv::Mat(H, W, CV_32F, cv::Scalar(o.appearance_cap));
    if (!models_[l].valid()) continue;
    const Eigen::Vector4d mu = models_[l].mean;
    const Eigen::Matrix4d ic = models_[l].inv_cov;
    for (int y = 0; y < H; ++y) {
      const cv::Vec4f* f = features.ptr<cv::Vec4f>(y);
      float* d = dist[l].ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        const Eigen::Vector4d v = Eigen::Vector4d(f[x][0], f[x][1], f[x][2], f[x][3]) - mu;
        d[x] = static_cast<float>(std::sqrt(std::max(0.0, v.dot(ic * v))));
      }
    }
  }
  const int bg_dims = 4 + (L - 1);
  // The augmented feature Phi_BG at (x, y) into out[0 .. bg_dims).
  auto augmented = [&](int x, int y, double* out) {
    const cv::Vec4f f = features.at<cv::Vec4f>(y, x);
    for (int i = 0; i < 4; ++i) out[i] = f[i];
    for (int l = 1; l < L; ++l)
      out[3 + l] = std::min<double>(dist[l].at<float>(y, x), o.appearance_cap) / o.appearance_cap;
  };
  if (o.refit_models || background_.empty()) {
    const Eigen::MatrixXd s = collect(
        0, bg_dims, [&](int x, int y, Eigen::RowVectorXd& row) { augmented(x, y, row.data()); });
    if (s.rows() >= 12) {
      const double r = o.background_regularization;
      models_[0] = BlendAppearance(models_[0], FitAppearance(s, r), o.forget, r);
      background_ = BlendMixture(
          background_, FitMixture(s, o.background_components, background_, r), o.forget, r);
    }
  }
  dist[0] = cv::Mat(H, W, CV_32F, cv::Scalar(o.appearance_cap));
  if (!background_.empty()) {
    // q = min_k d^T C_k^-1 d, d = phi_bg - mean_k, per pixel without
    // allocation: means and inverses as flat row-major arrays.
    const int K = static_cast<int>(background_.size()), D = bg_dims;
    std::vector<double> means(static_cast<size_t>(K) * D), invs(static_cast<size_t>(K) * D * D);
    for (int k = 0; k < K; ++k) {
      for (int i = 0; i < D; ++i) {
        means[k * D + i] = background_[k].mean(i);
        for (int j = 0; j < D; ++j) invs[(k * D + i) * D + j] = background_[k].inv_cov(i, j);
      }
    }
    std::vector<double> phi(D), d(D);
    for (int y = 0; y < H; ++y) {
      float* out = dist[0].ptr<float>(y);
      for (int x = 0; x < W; ++x) {
        augmented(x, y, phi.data());
        double best = std::numeric_limits<double>::infinity();
        for (int k = 0; k < K; ++k) {
          for (int i = 0; i < D; ++i) d[i] = phi[i] - means[k * D + i];
          double q = 0;
          const double* A = &invs[static_cast<size_t>(k) * D * D];
          for (int i = 0; i < D; ++i) {
            double r = 0;
            for (int j = 0; j < D; ++j) r += A[i * D + j] * d[j];
            q += d[i] * r;
          }
          best = std::min(best, q);
        }
        out[x] = static_cast<float>(std::sqrt(std::max(0.0, best)));
      }
    }
  }
  result.ms_appearance = MsSince(t0);

  // Energy: data Ep x Ea, contrast-sensitive Potts.
  t0 = std::chrono::steady_clock::now();
  GridEnergy E;
  E.width = W;
  E.height = H;
  E.num_labels = L;
  E.data.resize(static_cast<size_t>(N) * L);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const int p = y * W + x;
      for (int l = 0; l < L; ++l) {
        const float ep =
            o.use_prior ? static_cast<float>(1.0 - h[l].at<float>(y, x) + o.prior_floor) : 1.0f;
        const float ea = static_cast<float>(
            std::min<double>(dist[l].at<float>(y, x) + o.appearance_floor, o.appearance_cap));
        E.data[static_cast<size_t>(p) * L + l] = ep * ea;
      }
    }
  }
  cv::Mat imgf;
  raw.convertTo(imgf, CV_32FC3);
  double sum2 = 0;
  int count = 0;
  auto diff2 = [&](int x0, int y0, int x1, int y1) {
    const cv::Vec3f d = imgf.at<cv::Vec3f>(y0, x0) - imgf.at<cv::Vec3f>(y1, x1);
    return static_cast<double>(d.dot(d));
  };
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      if (x + 1 < W) {
        sum2 += diff2(x, y, x + 1, y);
        ++count;
      }
      if (y + 1 < H) {
        sum2 += diff2(x, y, x, y + 1);
        ++count;
      }
    }
  }
  const double inv2s2 = 1.0 / (2.0 * std::max(1e-6, sum2 / std::max(1, count)));
  E.horizontal.resize(static_cast<size_t>(H) * std::max(0, W - 1));
  E.vertical.resize(static_cast<size_t>(std::max(0, H - 1)) * W);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x + 1 < W; ++x)
      E.horizontal[y * (W - 1) + x] =
          static_cast<float>(o.smoothness * std::exp(-diff2(x, y, x + 1, y) * inv2s2));
  }
  for (int y = 0; y + 1 < H; ++y) {
    for (int x = 0; x < W; ++x)
      E.vertical[y * W + x] =
          static_cast<float>(o.smoothness * std::exp(-diff2(x, y, x, y + 1) * inv2s2));
  }
  // Materials are impossible far from where the prior puts them (support
  // dilated by the ROI margin): their expansions only touch that support.
  if (o.use_prior) {
    const cv::Mat kernel = cv::getStructuringElement(
        cv::MORPH_ELLIPSE, cv::Size(2 * o.roi_margin_px + 1, 2 * o.roi_margin_px + 1));
    for (int l = 1; l < L; ++l) {
      cv::Mat support;
      cv::dilate(h[l] > 0.0f, support, kernel);
      for (int y = 0; y < H; ++y) {
        const std::uint8_t* sp = support.ptr<std::uint8_t>(y);
        for (int x = 0; x < W; ++x) {
          if (!sp[x]) E.data[static_cast<size_t>(y * W + x) * L + l] = kForbiddenCost;
        }
      }
    }
  }
  result.roi = roi;
  if (o.keep_costs) {
    for (int l = 0; l < L; ++l) {
      cv::Mat c(H, W, CV_32F);
      for (int p = 0; p < N; ++p)
        c.at<float>(p / W, p % W) = E.data[static_cast<size_t>(p) * L + l];
      result.data_cost.push_back(c);
      result.appearance_distance.push_back(dist[l].clone());
    }
  }
  GraphCutOptions gco = o.graph_cut;
  gco.skip_label.assign(L, false);
  for (int l = 1; l < L; ++l) gco.skip_label[l] = !models_[l].valid();  // nothing to expand
  const GraphCutResult gc = MinimizeGridEnergy(E, gco);
  cv::Mat roi_labels(H, W, CV_8U, const_cast<std::uint8_t*>(gc.labels.data()));
  roi_labels.copyTo(result.labels(roi));
  result.ms_graph_cut = MsSince(t0);

  // Quality signals.
  SegmentationQuality& q = result.quality;
  q.area.assign(L, 0);
  for (int p = 0; p < N; ++p) q.area[gc.labels[p]] += 1;
  q.area[0] += image.total() - N;
  q.area_change.assign(L, 0);
  for (int l = 0; l < L; ++l) {
    if (previous_area_[l] >= 0)
      q.area_change[l] = std::abs(q.area[l] - previous_area_[l]) / std::max(1.0, previous_area_[l]);
    previous_area_[l] = q.area[l];
  }
  int inter = 0, uni = 0;
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const bool seg = gc.labels[y * W + x] != 0;
      const bool pri = h[0].at<float>(y, x) < 0.5f;
      inter += seg && pri;
      uni += seg || pri;
    }
  }
  q.prior_iou = uni > 0 ? static_cast<double>(inter) / uni : 1.0;
  q.energy_per_pixel = gc.energy / N;
  return result;
}

}  // namespace stagecap
