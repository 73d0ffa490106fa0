#include <random>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>

#include "body/actor.h"
#include "core/camera_ring.h"
#include "segmentation/appearance.h"
#include "segmentation/features.h"
#include "segmentation/graph_cut.h"
#include "segmentation/pose_prior.h"

namespace stagecap {
namespace {

double SumOfDistances(const Eigen::MatrixXd& pts, const Eigen::VectorXd& y) {
  double s = 0;
  for (int i = 0; i < pts.rows(); ++i) s += (pts.row(i).transpose() - y).norm();
  return s;
}

TEST_CASE("Weiszfeld finds the geometric median (vs brute force)") {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 1);
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::MatrixXd pts(7, 2);
    for (int i = 0; i < 7; ++i) pts.row(i) << n(rng), n(rng);
    const Eigen::VectorXd m = WeiszfeldMedian(pts, 500, 1e-12);
    // Brute force on a fine grid around the data.
    double best = 1e30;
    for (double x = -3; x <= 3; x += 0.01)
      for (double y = -3; y <= 3; y += 0.01)
        best = std::min(best, SumOfDistances(pts, Eigen::Vector2d(x, y)));
    CHECK(SumOfDistances(pts, m) <= best + 1e-6);
  }
  // Collinear odd set: the middle point; robust to an outlier (the mean is not).
  Eigen::MatrixXd line(5, 1);
  line << 0, 1, 2, 3, 100;
  CHECK(WeiszfeldMedian(line, 500, 1e-12)(0) == Approx(2.0).margin(1e-6));
}

TEST_CASE("appearance models: Mahalanobis distance of the fitted distribution") {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0, 1);
  Eigen::MatrixXd s(4000, 3);
  for (int i = 0; i < s.rows(); ++i)
    s.row(i) << 0.5 + 0.1 * n(rng), -0.2 + 0.02 * n(rng), 0.3 + 0.05 * n(rng);
  const AppearanceModel m = FitAppearance(s, 1e-6);
  CHECK((m.mean - Eigen::Vector3d(0.5, -0.2, 0.3)).norm() < 0.01);
  CHECK(m.Distance2(Eigen::Vector3d(0.6, -0.2, 0.3)) ==
        Approx(1.0).epsilon(0.1));  // one sigma along x
  CHECK(m.Distance2(Eigen::Vector3d(0.5, -0.18, 0.3)) ==
        Approx(1.0).epsilon(0.1));  // one sigma along y
}

GridEnergy RandomEnergy(std::mt19937_64& rng, int w, int h, int L) {
  std::uniform_real_distribution<float> u(0, 1);
  GridEnergy e;
  e.width = w;
  e.height = h;
  e.num_labels = L;
  for (int i = 0; i < w * h * L; ++i) e.data.push_back(u(rng) * 2);
  for (int i = 0; i < h * (w - 1); ++i) e.horizontal.push_back(u(rng));
  for (int i = 0; i < (h - 1) * w; ++i) e.vertical.push_back(u(rng));
  return e;
}

double Exhaustive(const GridEnergy& e) {
  const int n = e.width * e.height;
  std::vector<std::uint8_t> l(n, 0);
  double best = 1e30;
  while (true) {
    best = std::min(best, e.Evaluate(l));
    int i = 0;
    while (i < n && ++l[i] == e.num_labels) l[i++] = 0;
    if (i == n) break;
  }
  return best;
}

TEST_CASE("background mixture: k-means recovers separated clusters, seeded by the previous") {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n01(0, 1);
  const Eigen::Vector3d truth[3] = {{0, 0, 0}, {1, 0, 0.5}, {0, 1, -0.5}};
  const double sds[3] = {0.05, 0.1, 0.03};
  Eigen::MatrixXd samples(900, 3);
  for (int i = 0; i < 900; ++i) {
    const int c = i % 3;
    for (int d = 0; d < 3; ++d) samples(i, d) = truth[c](d) + sds[c] * n01(rng);
  }
  const auto mixture = FitMixture(samples, 3, {}, 1e-6);
  REQUIRE(mixture.size() == 3);
  for (const Eigen::Vector3d& t : truth) {
    double best = 1e9, sd = 0;
    for (const auto& m : mixture) {
      if ((m.mean - t).norm() < best) {
        best = (m.mean - t).norm();
        sd = std::sqrt(m.cov(0, 0));
      }
    }
    CHECK(best < 0.03);
    CHECK(sd < 0.12);  // one cluster each: a merged pair would have sd ~0.5
  }
  // A point between the clusters is far from every component, a cluster
  // centre is close; the single model cannot tell them apart as well.
  const Eigen::Vector3d between = (truth[1] + truth[2]) / 2;
  CHECK(MixtureDistance(mixture, truth[2]) < 1.0);
  CHECK(MixtureDistance(mixture, between) > 8.0);
  const AppearanceModel single = FitAppearance(samples, 1e-6);
  CHECK(std::sqrt(single.Distance2(between)) < 3.0);
  // Seeded by the previous mixture the components keep their order.
  Eigen::MatrixXd shifted = samples;
  shifted.col(0).array() += 0.05;
  const auto next = FitMixture(shifted, 3, mixture, 1e-6);
  REQUIRE(next.size() == 3);
  for (int c = 0; c < 3; ++c) CHECK((next[c].mean - mixture[c].mean).norm() < 0.08);
  // Blending moves each component part of the way.
  const auto blended = BlendMixture(mixture, next, 0.5, 1e-6);
  for (int c = 0; c < 3; ++c)
    CHECK((blended[c].mean - (mixture[c].mean + next[c].mean) / 2).norm() < 1e-12);
}

TEST_CASE("graph cuts: exact for 2 labels, within 2x for more (vs exhaustive search)") {
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 30; ++trial) {
    const GridEnergy e2 = RandomEnergy(rng, 4, 3, 2);
    const GraphCutResult r2 = MinimizeGridEnergy(e2);
    CHECK(r2.energy == Approx(Exhaustive(e2)).epsilon(1e-5));
    CHECK(r2.energy == Approx(e2.Evaluate(r2.labels)).epsilon(1e-9));
  }
  double worst_ratio = 1;
  for (int trial = 0; trial < 15; ++trial) {
    const GridEnergy e3 = RandomEnergy(rng, 3, 3, 3);
    const double opt = Exhaustive(e3);
    const GraphCutResult r3 = MinimizeGridEnergy(e3);
    CHECK(r3.energy <= 2 * opt + 1e-6);
    worst_ratio = std::max(worst_ratio, r3.energy / opt);
  }
  // Forbidden labels (data cost kForbiddenCost) are respected and the bound holds.
  for (int trial = 0; trial < 15; ++trial) {
    GridEnergy e = RandomEnergy(rng, 3, 3, 3);
    for (int p = 0; p < 9; ++p) {
      if (p % 2 == 0) e.data[p * 3 + 1] = kForbiddenCost;  // label 1 only on odd pixels
    }
    const double opt = Exhaustive(e);
    const GraphCutResult r = MinimizeGridEnergy(e);
    for (int p = 0; p < 9; p += 2) CHECK(r.labels[p] != 1);
    CHECK(r.energy <= 2 * opt + 1e-6);
    worst_ratio = std::max(worst_ratio, r.energy / opt);
  }
  INFO("worst alpha-expansion / optimum " << worst_ratio);
  CHECK(worst_ratio < 1.2);  // in practice close to the optimum
}

// The dominance reduction is exact: the best labelling that agrees with the
// fixed pixels is a global optimum, and the 2-label cut over the remaining
// band equals the cut over every pixel.
TEST_CASE("graph cuts: the dominance reduction keeps an optimum") {
  std::mt19937_64 rng(19);
  int fixed_total = 0, pixels_total = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const int L = 2 + trial % 2;
    GridEnergy e = RandomEnergy(rng, 4, 3, L);
    for (float& d : e.data) d *= 3;  // confident data: many pixels settle
    const std::vector<std::uint8_t> fixed = DominatedPixels(e);
    const int n = e.width * e.height;
    double best_consistent = 1e30;
    std::vector<std::uint8_t> l(n, 0);
    while (true) {
      bool consistent = true;
      for (int p = 0; p < n; ++p) consistent &= fixed[p] == kFreePixel || fixed[p] == l[p];
      if (consistent) best_consistent = std::min(best_consistent, e.Evaluate(l));
      int i = 0;
      while (i < n && ++l[i] == e.num_labels) l[i++] = 0;
      if (i == n) break;
    }
    CHECK(best_consistent == Approx(Exhaustive(e)).epsilon(1e-6));
    for (int p = 0; p < n; ++p) fixed_total += fixed[p] != kFreePixel;
    pixels_total += n;
  }
  INFO("fixed " << fixed_total << " of " << pixels_total);
  CHECK(fixed_total > pixels_total / 4);  // the test exercises the reduction
  for (int trial = 0; trial < 5; ++trial) {
    GridEnergy e = RandomEnergy(rng, 60, 40, 2);
    for (float& d : e.data) d *= 3;
    GraphCutOptions all;
    all.fix_dominated = false;
    const GraphCutResult reduced = MinimizeGridEnergy(e), full = MinimizeGridEnergy(e, all);
    CHECK(reduced.free_pixels < 60 * 40 / 2);
    CHECK(full.free_pixels == 60 * 40);
    CHECK(reduced.energy == Approx(full.energy).epsilon(1e-6));
  }
}

// Row spans (pixels outside them background only) change nothing: the same
// labels, energy and free pixels as the energy without them.
TEST_CASE("graph cuts: row spans give the result of the whole grid") {
  std::mt19937_64 rng(23);
  for (int trial = 0; trial < 8; ++trial) {
    const int W = 50, H = 40, L = 2 + trial % 4;
    GridEnergy e = RandomEnergy(rng, W, H, L);
    std::vector<int> begin(H), end(H);
    for (int y = 0; y < H; ++y) {
      // An ellipse-like region, some rows empty.
      const double r = 1 - std::pow((y - H / 2.0) / (H / 2.5), 2);
      const int half = r > 0 ? static_cast<int>(W / 2.2 * std::sqrt(r)) : 0;
      begin[y] = half > 0 ? W / 2 - half + static_cast<int>(rng() % 3) : 0;
      end[y] = half > 0 ? W / 2 + half : 0;
      for (int x = 0; x < W; ++x) {
        if (x >= begin[y] && x < end[y]) continue;
        float* d = &e.data[static_cast<size_t>(y * W + x) * L];
        d[0] = 0;
        for (int l = 1; l < L; ++l) d[l] = kForbiddenCost;
      }
    }
    const GraphCutResult whole = MinimizeGridEnergy(e);
    e.span_begin = begin;
    e.span_end = end;
    const GraphCutResult spans = MinimizeGridEnergy(e);
    CHECK(spans.labels == whole.labels);
    CHECK(spans.energy == whole.energy);  // the same sums in the same order
    CHECK(spans.free_pixels == whole.free_pixels);
    CHECK(spans.energy == Approx(e.Evaluate(spans.labels)).epsilon(1e-12));
    CHECK(DominatedPixels(e) == DominatedPixels([&] {
            GridEnergy plain = e;
            plain.span_begin.clear();
            plain.span_end.clear();
            return plain;
          }()));
  }
}

// Spans like the segmenter's: an ellipse-like region per row, some rows
// empty; outside them only the background (D(0) = 0, the rest forbidden).
void AddEllipseSpans(std::mt19937_64& rng, GridEnergy* e) {
  const int W = e->width, H = e->height, L = e->num_labels;
  e->span_begin.assign(H, 0);
  e->span_end.assign(H, 0);
  for (int y = 0; y < H; ++y) {
    const double r = 1 - std::pow((y - H / 2.0) / (H / 2.5), 2);
    const int half = r > 0 ? static_cast<int>(W / 2.2 * std::sqrt(r)) : 0;
    e->span_begin[y] = half > 0 ? W / 2 - half + static_cast<int>(rng() % 3) : 0;
    e->span_end[y] = half > 0 ? W / 2 + half : 0;
    for (int x = 0; x < W; ++x) {
      if (x >= e->span_begin[y] && x < e->span_end[y]) continue;
      float* d = &e->data[static_cast<size_t>(y * W + x) * L];
      d[0] = 0;
      for (int l = 1; l < L; ++l) d[l] = kForbiddenCost;
    }
  }
}

// The coarse grid: its data are the blocks' sums and each boundary pays the
// cheapest fine edge within a pixel of it, so a blockwise labelling costs no
// more on the coarse grid than on the fine one, and exactly as much where
// the fine weights are uniform (odd sizes, spans and forbidden labels too).
TEST_CASE("graph cuts: the coarse grid bounds the fine energy of blockwise labels") {
  std::mt19937_64 rng(29);
  for (int trial = 0; trial < 12; ++trial) {
    const int W = 9 + trial % 4, H = 8 + trial % 3, L = 2 + trial % 3;
    GridEnergy e = RandomEnergy(rng, W, H, L);
    for (int p = 0; p < W * H; ++p) {
      if (rng() % 5 == 0) e.data[static_cast<size_t>(p) * L + 1 + rng() % (L - 1)] = kForbiddenCost;
    }
    if (trial % 2 == 1) AddEllipseSpans(rng, &e);
    GridEnergy uniform = e;
    std::fill(uniform.horizontal.begin(), uniform.horizontal.end(), 0.7f);
    std::fill(uniform.vertical.begin(), uniform.vertical.end(), 0.7f);
    const GridEnergy c = CoarsenGridEnergy(e), cu = CoarsenGridEnergy(uniform);
    REQUIRE(c.width == (W + 1) / 2);
    REQUIRE(c.height == (H + 1) / 2);
    for (int k = 0; k < 20; ++k) {
      // A random blockwise labelling among each block's allowed labels.
      std::vector<std::uint8_t> coarse(c.width * c.height), fine(W * H);
      for (int b = 0; b < c.width * c.height; ++b) {
        std::vector<int> ok;
        for (int l = 0; l < L; ++l) {
          if (c.Data(b, l) < kForbiddenCost) ok.push_back(l);
        }
        REQUIRE(!ok.empty());  // the background is never forbidden here
        coarse[b] = static_cast<std::uint8_t>(ok[rng() % ok.size()]);
      }
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) fine[y * W + x] = coarse[(y / 2) * c.width + x / 2];
      CHECK(c.Evaluate(coarse) <= e.Evaluate(fine) + 1e-4);
      CHECK(cu.Evaluate(coarse) == Approx(uniform.Evaluate(fine)).epsilon(1e-5));
    }
  }
}

// A contrast-sensitive energy like the segmenter's: shapes whose edges miss
// the 2 x 2 block grid (odd offsets, a bar 3 px wide), noisy data, weights
// lambda in smooth regions and near 0 across the shapes' edges. The banded
// coarse-to-fine cut finds what the full-resolution cut finds.
TEST_CASE("graph cuts: the banded coarse-to-fine cut matches the full-resolution cut") {
  std::mt19937_64 rng(31);
  std::normal_distribution<float> noise(0, 0.6f);
  const int W = 96, H = 72, L = 4;
  std::vector<std::uint8_t> truth(W * H, 0);
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      std::uint8_t& t = truth[y * W + x];
      if (x >= 11 && x < 40 && y >= 9 && y < 50) t = 1;  // a torso
      if (x >= 45 && x < 48 && y >= 5 && y < 61) t = 2;  // a thin bar at an odd offset
      if ((x - 70) * (x - 70) + (y - 30) * (y - 30) < 49) t = 3;  // a hand
    }
  }
  for (int trial = 0; trial < 3; ++trial) {
    GridEnergy e;
    e.width = W;
    e.height = H;
    e.num_labels = L;
    e.data.resize(static_cast<size_t>(W) * H * L);
    for (int p = 0; p < W * H; ++p) {
      for (int l = 0; l < L; ++l)
        e.data[static_cast<size_t>(p) * L + l] =
            std::max(0.0f, (l == truth[p] ? 0.5f : 2.0f) + noise(rng));
    }
    const float lambda = 3;
    for (int y = 0; y < H; ++y)
      for (int x = 0; x + 1 < W; ++x)
        e.horizontal.push_back(truth[y * W + x] != truth[y * W + x + 1] ? 0.05f : lambda);
    for (int y = 0; y + 1 < H; ++y)
      for (int x = 0; x < W; ++x)
        e.vertical.push_back(truth[y * W + x] != truth[(y + 1) * W + x] ? 0.05f : lambda);
    if (trial == 2) AddEllipseSpans(rng, &e);  // clips the shapes: the truth no longer applies
    GraphCutOptions banded;
    banded.coarse_levels = 1 + trial % 2;
    const GraphCutResult fine = MinimizeGridEnergy(e), ctf = MinimizeGridEnergy(e, banded);
    CHECK(ctf.band_pixels > 0);
    CHECK(ctf.band_pixels < W * H / 2);  // the band, not the grid
    CHECK(ctf.energy == Approx(e.Evaluate(ctf.labels)).epsilon(1e-9));
    CHECK(ctf.energy <= fine.energy * 1.01);
    int agree = 0, correct = 0;
    for (int p = 0; p < W * H; ++p) {
      agree += ctf.labels[p] == fine.labels[p];
      correct += ctf.labels[p] == truth[p];
    }
    CHECK(agree >= W * H * 99 / 100);
    if (trial < 2) {
      CHECK(correct >= W * H * 99 / 100);
      int bar = 0;  // the thin bar survives the coarse level
      for (int p = 0; p < W * H; ++p) bar += truth[p] == 2 && ctf.labels[p] == 2;
      CHECK(bar >= 3 * 56 * 9 / 10);
    }
  }
}

TEST_CASE("features are invariant to brightness (scaling the image by 0.5)") {
  cv::Mat img(64, 64, CV_8UC3);
  cv::RNG rng(2);
  rng.fill(img, cv::RNG::UNIFORM, 60, 256);  // keep away from the dark threshold and 8-bit steps
  cv::Mat half;
  img.convertTo(half, CV_8UC3, 0.5);
  const cv::Mat a = ComputeFeatures(img), b = ComputeFeatures(half);
  // 8-bit rounding of the halved image moves s by at most ~1/30 and h slightly.
  CHECK(cv::norm(a, b, cv::NORM_INF) < 0.05);
  // A grey pixel has no hue: features 0 in the hue components.
  cv::Mat grey(1, 1, CV_8UC3, cv::Scalar(120, 120, 120));
  CHECK(cv::norm(ComputeFeatures(grey), cv::NORM_INF) == 0);
  // A saturated red and a saturated green differ.
  cv::Mat rg(1, 2, CV_8UC3);
  rg.at<cv::Vec3b>(0, 0) = cv::Vec3b(0, 0, 200);
  rg.at<cv::Vec3b>(0, 1) = cv::Vec3b(0, 200, 0);
  const cv::Mat f = ComputeFeatures(rg);
  CHECK(cv::norm(f.at<cv::Vec3f>(0, 0) - f.at<cv::Vec3f>(0, 1)) > 1.0);
}

TEST_CASE("feature planes are the same floats as the feature image") {
  cv::Mat img(37, 53, CV_8UC3);  // odd sizes; a view with a row stride of its own
  cv::RNG rng(7);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  img(cv::Rect(0, 0, 5, 5)).setTo(cv::Scalar(3, 3, 3));  // dark: Phi = 0
  const cv::Mat view = img(cv::Rect(4, 3, 41, 29));
  const cv::Mat f = ComputeFeatures(view);
  const size_t stride = view.total() + 11;
  std::vector<float> planes(3 * stride, -1.0f);
  ComputeFeaturePlanes(view, FeatureOptions{}, planes.data(), stride);
  int differ = 0;
  for (int y = 0; y < view.rows; ++y)
    for (int x = 0; x < view.cols; ++x)
      for (int c = 0; c < 3; ++c)
        differ += planes[c * stride + y * view.cols + x] != f.at<cv::Vec3f>(y, x)[c];
  CHECK(differ == 0);
  CHECK(planes[stride - 1] == -1.0f);  // nothing written past a plane
}

// Without spread every sample is the predicted pose, so H_l is exactly the
// indicator of the predicted pose's label map (at resolution 1, no
// resampling); with spread the shares stay a distribution.
TEST_CASE("pose prior: no spread reproduces the label map, shares sum to 1") {
  const Actor actor = BuildDefaultActor();
  const Skeleton& sk = actor.skeleton;
  CameraRingOptions ring;
  ring.look_at_world = {0, 0, 0.95};
  ring.width = 320;
  ring.height = 240;
  ring.distortion = {-0.08, 0.01, 0, 0, 0};
  const Camera cam = MakeCameraRing(ring)[1];
  Eigen::VectorXd q = sk.RestPose();
  q(sk.joint(sk.JointIndex("l_shoulder")).dofs[0]) = -1.0;
  q(sk.joint(sk.JointIndex("r_elbow")).dofs[0]) = 0.8;
  q = sk.ClampToLimits(q);
  const int L = actor.MaxLabel() + 1;
  for (PriorRenderer renderer : {PriorRenderer::kMesh, PriorRenderer::kSogSplat}) {
    PosePriorOptions o;
    o.renderer = renderer;
    o.resolution_scale = 1.0;
    o.max_render_pixels = 0;  // render at full size
    o.rotation_sigma_deg = 0;
    o.translation_sigma_m = 0;
    o.motion_gain = 0;
    o.samples = 3;
    const auto prior = ComputePosePrior(actor, q, Eigen::VectorXd(), cam, L, o);
    cv::Mat labels;
    if (renderer == PriorRenderer::kMesh) {
      PosedMesh posed;
      actor.PoseMesh(sk.ForwardKinematics(q), &posed, /*low_res=*/true);
      RenderTarget t;
      t.Reset(cam.width, cam.height, false, true);
      RenderMesh(cam, actor.View(posed, /*low_res=*/true), Lighting{}, &t);
      labels = t.labels;
    } else {
      std::vector<Gaussian2d> g2;
      ProjectSog(actor.sog, sk.ForwardKinematics(q), cam, &g2);
      labels = cv::Mat::zeros(cam.height, cam.width, CV_8U);
      SplatSogLabels(g2, &labels);
    }
    REQUIRE(cv::countNonZero(labels) > 1000);
    for (int l = 0; l < L; ++l) {
      cv::Mat expected;
      cv::Mat(labels == l).convertTo(expected, CV_32F, 1.0 / 255);
      INFO("renderer " << static_cast<int>(renderer) << " label " << l);
      CHECK(cv::norm(prior[l], expected, cv::NORM_INF) < 1e-5);
    }
    // Without spread the most likely labels are the rendered label map.
    CHECK(cv::countNonZero(MostLikelyLabels(prior) != labels) == 0);
  }
  PosePriorOptions spread;  // defaults: 16 samples in antithetic pairs, 2 deg
  const auto prior = ComputePosePrior(actor, q, Eigen::VectorXd(), cam, L, spread);
  cv::Mat sum = cv::Mat::zeros(cam.height, cam.width, CV_32F);
  for (const cv::Mat& h : prior) {
    double lo, hi;
    cv::minMaxLoc(h, &lo, &hi);
    CHECK(lo >= 0);
    CHECK(hi <= 1 + 1e-6);
    sum += h;
  }
  CHECK(cv::norm(sum, cv::Mat::ones(sum.size(), CV_32F), cv::NORM_INF) < 1e-5);
  // MapsOver: views of the maps inside the prior's box, H_0 = 1 padding beyond it.
  {
    const PosePrior pp = PosePrior::FromFullMaps(prior);
    REQUIRE(pp.roi.area() > 0);
    const cv::Rect inside(pp.roi.x + 2, pp.roi.y + 3, pp.roi.width / 2, pp.roi.height / 2);
    const std::vector<cv::Mat> views = pp.MapsOver(inside);
    const cv::Rect beyond(pp.roi.x - 5, pp.roi.y - 4, pp.roi.width + 10, pp.roi.height + 8);
    const std::vector<cv::Mat> padded = pp.MapsOver(beyond);
    const cv::Rect image(0, 0, cam.width, cam.height);
    for (int l = 0; l < L; ++l) {
      CHECK(views[l].datastart == pp.h[l].datastart);  // no copy
      CHECK(cv::norm(views[l], prior[l](inside), cv::NORM_INF) == 0);
      REQUIRE(padded[l].size() == beyond.size());
      const cv::Rect in_image = beyond & image;
      CHECK(cv::norm(padded[l](in_image - beyond.tl()), prior[l](in_image), cv::NORM_INF) == 0);
    }
  }
  // Spread makes the boundary uncertain: some pixels are neither 0 nor 1.
  CHECK(cv::countNonZero((prior[3] > 0.05f) & (prior[3] < 0.95f)) > 100);
  // The most likely label has the largest share at every pixel.
  const cv::Mat most = MostLikelyLabels(prior);
  for (int y = 0; y < most.rows; y += 3) {
    for (int x = 0; x < most.cols; x += 3) {
      const int m = most.at<std::uint8_t>(y, x);
      for (int l = 0; l < L; ++l) REQUIRE(prior[m].at<float>(y, x) >= prior[l].at<float>(y, x));
    }
  }
}

TEST_CASE("pose prior: antithetic samples mirror each other about the prediction") {
  const Actor actor = BuildDefaultActor();
  const Skeleton& sk = actor.skeleton;
  Eigen::VectorXd q = sk.RestPose();
  q(sk.joint(sk.JointIndex("l_elbow")).dofs[0]) = 0.6;
  q(sk.joint(sk.JointIndex("r_knee")).dofs[0]) = 0.5;
  q = sk.ClampToLimits(q);
  Eigen::VectorXd velocity = Eigen::VectorXd::Zero(q.size());
  velocity(sk.joint(sk.JointIndex("l_elbow")).dofs[0]) = 0.05;  // rad per frame: a wider sigma
  PosePriorOptions o;
  o.samples = 16;
  o.antithetic = true;
  const PriorSamples s = SamplePriorPoses(actor, q, velocity, o, 7);
  REQUIRE(s.poses.size() == 16);
  REQUIRE(s.states.size() == 16);
  int mirrored = 0, clamped = 0;  // DOFs of the pairs
  for (int k = 0; k + 1 < 16; k += 2) {
    const Eigen::VectorXd& a = s.poses[k];
    const Eigen::VectorXd& b = s.poses[k + 1];
    CHECK((a - q).norm() > 1e-3);  // a real draw, not the prediction
    for (int d = 0; d < q.size(); ++d) {
      // Equal offsets of opposite sign, except where a joint limit clamped one.
      if (std::abs((a(d) - q(d)) + (b(d) - q(d))) < 1e-12) {
        ++mirrored;
      } else {
        ++clamped;
        const Dof& dof = sk.dofs()[d];
        const auto at_limit = [&](double x) { return x == dof.min || x == dof.max; };
        CHECK((at_limit(a(d)) || at_limit(b(d))));
      }
    }
  }
  CHECK(mirrored > 8 * q.size() * 3 / 4);
  CHECK(mirrored + clamped == 8 * q.size());
  // Independent draws are not mirrored.
  o.antithetic = false;
  const PriorSamples iid = SamplePriorPoses(actor, q, velocity, o, 7);
  int iid_mirrored = 0;
  for (int d = 0; d < q.size(); ++d)
    iid_mirrored += std::abs((iid.poses[0](d) - q(d)) + (iid.poses[1](d) - q(d))) < 1e-12;
  CHECK(iid_mirrored < q.size() / 4);
  // The same poses for the same seeds (every view draws the same samples).
  const PriorSamples again = SamplePriorPoses(actor, q, velocity, o, 7);
  for (int k = 0; k < 16; ++k) CHECK(again.poses[k] == iid.poses[k]);
}

}  // namespace
}  // namespace stagecap
