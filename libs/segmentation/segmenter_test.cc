// End to end: segment the simulator's test session (a white -> blue light
// switch at frame 15) with the pose prior from the ground-truth pose, and
// compare with the ground-truth label maps.
#include "segmentation/segmenter.h"

#include <iostream>

#include <catch2/catch.hpp>

#include "io/session.h"
#include "segmentation/pose_prior.h"
#include "sim/simulator.h"
#include "support/shared_data.h"

namespace stagecap {
namespace {

struct Iou {
  double foreground = 0, material = 0;
};

Iou Compare(const cv::Mat& labels, const cv::Mat& gt, int num_labels) {
  Iou r;
  const cv::Mat a = labels > 0, b = gt > 0;
  r.foreground =
      static_cast<double>(cv::countNonZero(a & b)) / std::max(1, cv::countNonZero(a | b));
  int n = 0;
  for (int l = 1; l < num_labels; ++l) {
    const cv::Mat x = labels == l, y = gt == l;
    const int u = cv::countNonZero(x | y);
    if (cv::countNonZero(y) < 30) continue;  // too small to score
    r.material += static_cast<double>(cv::countNonZero(x & y)) / u;
    ++n;
  }
  r.material /= std::max(1, n);
  return r;
}

// The simulator's test session (written by the fixture step of ctest) and
// the simulator that made it (for the poses and the actor).
struct SwitchSession {
  static std::filesystem::path Dir() { return testing::BinaryDir() / "test_fixtures/sim_switch"; }
  static bool Present() {
    if (std::filesystem::exists(Dir() / "session.yaml")) return true;
    std::cout << "SKIPPED: the simulator fixture session is absent (run through ctest)\n";
    return false;
  }
  SessionReader session{Dir()};
  Simulator sim{LoadScenario((testing::SourceDir() / "tests/data/sim_test_switch.yaml").string())};
  const Actor& actor = sim.actor();
  const int num_labels = actor.MaxLabel() + 1;
};

TEST_CASE("material segmentation of a simulated session with a light switch") {
  if (!SwitchSession::Present()) return;
  SwitchSession fixture;
  SessionReader& session = fixture.session;
  const Actor& actor = fixture.actor;
  const int L = fixture.num_labels;
  PosePriorOptions prior;
  prior.rotation_sigma_deg = 3;
  std::array<Iou, 2> sum{};  // before / after the switch
  std::array<int, 2> count{};
  double ms = 0;
  int views = 0;
  for (int c = 0; c < static_cast<int>(session.cameras().size()); ++c) {
    MaterialSegmenter segmenter(L);
    for (int f = 1; f < 30; ++f) {
      const Eigen::VectorXd q = fixture.sim.PoseAt(f / 30.0),
                            velocity = q - fixture.sim.PoseAt((f - 1) / 30.0);
      const auto h = ComputePosePrior(actor, q, velocity, session.cameras()[c], L, prior, f);
      const SegmentationResult r = segmenter.Segment(session.ReadFrame(c, f), h);
      ms += r.ms_features + r.ms_appearance + r.ms_graph_cut;
      ++views;
      if (f < 4) continue;  // models settle
      const Iou iou = Compare(r.labels, session.ReadLabels(c, f), L);
      const int phase = f < 15 ? 0 : 1;
      sum[phase].foreground += iou.foreground;
      sum[phase].material += iou.material;
      ++count[phase];
    }
  }
  const double fg0 = sum[0].foreground / count[0], fg1 = sum[1].foreground / count[1];
  const double m0 = sum[0].material / count[0], m1 = sum[1].material / count[1];
  std::cout << "white light: foreground IoU " << fg0 << ", material IoU " << m0
            << "; blue light: " << fg1 << ", " << m1 << "; " << ms / views
            << " ms per 320x240 view\n";
  INFO("white light: foreground IoU " << fg0 << ", material IoU " << m0 << "; blue light: " << fg1
                                      << ", " << m1 << "; " << ms / views
                                      << " ms per 320x240 view");
  CHECK(fg0 > 0.85);
  CHECK(fg1 > 0.85);
  CHECK(m0 > 0.6);
  CHECK(m1 > 0.6);
}

// A ROI above the pixel budget is solved at the scale that brings it to the
// budget: the labels still follow the actor, the areas still cover the
// image, and the solved ROI holds about the budget's pixels.
TEST_CASE(
    "material segmentation: a ROI above max_roi_pixels, or an image above working_pixels, is "
    "solved at a reduced scale") {
  if (!SwitchSession::Present()) return;
  SwitchSession fixture;
  SessionReader& session = fixture.session;
  const Actor& actor = fixture.actor;
  const int L = fixture.num_labels;
  PosePriorOptions prior;
  prior.rotation_sigma_deg = 1;
  const int c = 0;
  SegmenterOptions budget;
  budget.max_roi_pixels = 6000;  // the ROI is about 9200 px: solved at 0.8
  SegmenterOptions working;
  working.working_pixels = 320 * 240 * 64 / 100;  // a 320 x 240 view solved at 0.8
  MaterialSegmenter full(L), reduced(L, budget), at_working(L, working), small_prior(L, working);
  double fg_full = 0, fg_reduced = 0, fg_working = 0, fg_small_prior = 0;
  int n = 0;
  for (int f = 1; f < 12; ++f) {
    const Eigen::VectorXd q = fixture.sim.PoseAt(f / 30.0);
    const PosePrior h =
        RenderPosePrior(actor, SamplePriorPoses(actor, q, Eigen::VectorXd(), prior, f),
                        session.cameras()[c], L, prior);
    const cv::Mat image = session.ReadFrame(c, f);
    const SegmentationResult a = full.Segment(image, h), b = reduced.Segment(image, h);
    const SegmentationResult w = at_working.Segment(image, h);
    // The prior rendered at the working resolution (as the tracker does).
    const Camera small_cam = SegmentationCamera(session.cameras()[c], working);
    REQUIRE(small_cam.width == 256);
    const PosePrior hs = RenderPosePrior(
        actor, SamplePriorPoses(actor, q, Eigen::VectorXd(), prior, f), small_cam, L, prior);
    const SegmentationResult sp = small_prior.Segment(image, hs);
    REQUIRE(sp.labels.size() == image.size());
    CHECK((sp.roi & a.roi).area() > 0.9 * a.roi.area());
    CHECK(sp.open_pixels < 0.75 * a.open_pixels);
    REQUIRE(a.roi.area() > budget.max_roi_pixels);  // the budget applies
    CHECK(b.roi == a.roi);
    CHECK(w.roi == a.roi);
    // Solved at 0.8: about 0.64 of the full resolution's open pixels.
    CHECK(w.open_pixels < 0.75 * a.open_pixels);
    CHECK(w.open_pixels > 0.5 * a.open_pixels);
    double area = 0;
    for (double x : b.quality.area) area += x;
    CHECK(area == Approx(static_cast<double>(image.total())).epsilon(0.02));
    CHECK(cv::countNonZero(b.labels(cv::Rect(0, 0, image.cols, image.rows)) > 0) > 0);
    if (f < 4) continue;  // models settle
    const cv::Mat gt = session.ReadLabels(c, f);
    fg_full += Compare(a.labels, gt, L).foreground;
    fg_reduced += Compare(b.labels, gt, L).foreground;
    fg_working += Compare(w.labels, gt, L).foreground;
    fg_small_prior += Compare(sp.labels, gt, L).foreground;
    ++n;
  }
  fg_full /= n;
  fg_reduced /= n;
  fg_working /= n;
  fg_small_prior /= n;
  INFO("foreground IoU: full resolution " << fg_full << ", reduced " << fg_reduced
                                          << ", working resolution " << fg_working
                                          << ", with the prior rendered at it " << fg_small_prior);
  // This actor is small (limbs 4-6 px wide at 320x240), so even 0.8 costs
  // some foreground (0.96 -> 0.86 measured); the budget is for large ROIs.
  CHECK(fg_reduced > 0.8);
  CHECK(fg_reduced > fg_full - 0.15);
  CHECK(fg_working > fg_full - 0.15);
  CHECK(fg_small_prior > fg_full - 0.15);
}

TEST_CASE("white balance: models fitted under white light still hold under a colour cast") {
  if (!SwitchSession::Present()) return;
  SwitchSession fixture;
  SessionReader& session = fixture.session;
  const Actor& actor = fixture.actor;
  const int L = fixture.num_labels;
  PosePriorOptions prior;
  prior.rotation_sigma_deg = 1;
  // Fit on a white-light frame, keep the models, segment a later white-light
  // frame and the same frame with its channels scaled as by a warm light
  // (B x 0.55, G x 0.85, R x 1.25: hue and saturation change).
  const int c = 0, f_fit = 5, f_test = 10;
  std::array<double, 2> material{};  // with / without the white balance
  for (int wb = 0; wb < 2; ++wb) {
    SegmenterOptions o;
    o.white_balance = wb == 0;
    o.refit_models = false;
    MaterialSegmenter segmenter(L, o);
    const auto prior_fit =
        ComputePosePrior(actor, fixture.sim.PoseAt(f_fit / 30.0), Eigen::VectorXd(),
                         session.cameras()[c], L, prior, f_fit);
    segmenter.Segment(session.ReadFrame(c, f_fit), prior_fit);
    const auto h = ComputePosePrior(actor, fixture.sim.PoseAt(f_test / 30.0), Eigen::VectorXd(),
                                    session.cameras()[c], L, prior, f_test);
    cv::Mat cast;
    cv::multiply(session.ReadFrame(c, f_test), cv::Scalar(0.55, 0.85, 1.25), cast);
    material[wb] =
        Compare(segmenter.Segment(cast, h).labels, session.ReadLabels(c, f_test), L).material;
  }
  std::cout << "material IoU under the cast with fixed models: white balance " << material[0]
            << ", without " << material[1] << "\n";
  INFO("material IoU under the cast with fixed models: white balance "
       << material[0] << ", without " << material[1]);
  CHECK(material[0] > 0.6);
  CHECK(material[0] > material[1] + 0.05);
}

}  // namespace
}  // namespace stagecap
