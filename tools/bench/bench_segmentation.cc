// Material segmentation speed per view and frame, single thread, split into
// prior, features, appearance and graph cut; OpenCV grabCut (initialised
// from the predicted silhouette's box, 3 iterations) on the same frames, and
// the ratio. Frames are rendered in-process from a built-in scenario at the
// requested resolution; the prior uses the exact pose (timing does not depend
// on its accuracy) and the tracker's options (TrackerOptions::prior). Printed, never asserted.
//
//   build/bin/bench_segmentation [--scenario stage_lights] [--size 640x480]
//                                [--frames 20] [--no-grabcut] [--repeat 1]
// --repeat N segments every view N times from the same segmenter state and
// counts each stage's fastest time: steadier figures on a shared machine.
#include <chrono>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>

#include "bench_util.h"
#include "core/malloc_tuning.h"
#include "segmentation/pose_prior.h"
#include "segmentation/segmenter.h"
#include "sim/simulator.h"
#include "tracking/tracker.h"

using namespace stagecap;

using bench::Ms;

int main(int argc, char** argv) {
  stagecap::TuneMallocForFrames(/*frame_buffers=*/true);  // as the CLI: no page faults per frame
  CLI::App app{"bench_segmentation: ms per view of the material segmentation"};
  std::string scenario_name = "stage_lights", size = "640x480";
  int frames = 20;
  bool no_grabcut = false;
  int repeat = 1;
  app.add_option("--scenario", scenario_name)->capture_default_str();
  app.add_option("--size", size, "WxH")->capture_default_str();
  app.add_option("--frames", frames)->capture_default_str();
  app.add_flag("--no-grabcut", no_grabcut);
  app.add_option("--repeat", repeat, "segment each view this many times, count the fastest")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  // The tracker's prior (its guided frames' sample count): what a view and
  // round of the tracker segments with.
  PosePriorOptions po = TrackerOptions{}.prior;
  app.add_option("--prior-samples", po.samples,
                 "poses drawn for the prior (default: the tracker's)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--prior-antithetic", po.antithetic,
                 "the prior's poses in mirrored pairs (true/false)")
      ->capture_default_str();
  SegmenterOptions so;
  app.add_option("--cut-levels", so.graph_cut.coarse_levels, "coarse levels of the graph cut")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  app.add_option("--cut-band", so.graph_cut.band_px,
                 "half-width of the graph cut's full-resolution band (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    cv::setNumThreads(1);
    const Scenario sc = bench::LoadScenarioAtSize(scenario_name, size);
    const int w = sc.cameras.width, h = sc.cameras.height;
    const Simulator sim(sc);
    const Actor& actor = sim.actor();
    const int L = actor.MaxLabel() + 1;
    const int nc = static_cast<int>(sim.cameras().size());
    std::vector<MaterialSegmenter> segmenters(nc, MaterialSegmenter(L, so));
    double prior = 0, feat = 0, app_ms = 0, cut = 0, grab = 0;
    double grab_fg_iou = 0, our_fg_iou = 0;
    double roi_px = 0, open_px = 0, free_px = 0;
    int views = 0, grab_views = 0;
    const int warmup = 2;  // models settle
    for (int f = 0; f < frames + warmup; ++f) {
      const double t = f / sc.cameras.fps;
      const Eigen::VectorXd q = sim.PoseAt(t), q1 = sim.PoseAt(t - 1 / sc.cameras.fps);
      // The prior's poses are drawn and skinned once per frame for every
      // view (as the tracker does); each view's share of that is counted.
      auto t_samples = std::chrono::steady_clock::now();
      const PriorSamples samples = SamplePriorPoses(actor, q, q - q1, po, f);
      const double ms_samples = Ms(t_samples) / nc;
      for (int c = 0; c < nc; ++c) {
        const Simulator::CameraFrame frame = sim.RenderSessionFrame(c, f, 1);
        PosePrior h_prior;
        SegmentationResult r;
        double ms_prior = 1e30, ms_feat = 1e30, ms_app = 1e30, ms_cut = 1e30;
        for (int k = 0; k < repeat; ++k) {
          MaterialSegmenter seg = segmenters[c];  // the same state every time
          auto t0 = std::chrono::steady_clock::now();
          // The prior at the segmentation's working resolution, as the tracker renders it.
          h_prior = RenderPosePrior(
              actor, samples, SegmentationCamera(sim.cameras()[c], SegmenterOptions{}), L, po);
          ms_prior = std::min(ms_prior, Ms(t0) + ms_samples);
          r = seg.Segment(frame.image, h_prior);
          ms_feat = std::min(ms_feat, r.ms_features);
          ms_app = std::min(ms_app, r.ms_appearance);
          ms_cut = std::min(ms_cut, r.ms_graph_cut);
          if (k + 1 == repeat) segmenters[c] = std::move(seg);
        }
        if (f < warmup) continue;
        prior += ms_prior;
        feat += ms_feat;
        app_ms += ms_app;
        cut += ms_cut;
        roi_px += r.roi.area();
        open_px += r.open_pixels;
        free_px += r.free_pixels;
        ++views;
        const cv::Mat gt_fg = frame.labels > 0;
        auto iou = [&](const cv::Mat& fg) {
          const double u = cv::countNonZero(fg | gt_fg);
          return u > 0 ? cv::countNonZero(fg & gt_fg) / u : 1.0;
        };
        our_fg_iou += iou(r.labels > 0);
        if (no_grabcut) continue;
        const auto t0 = std::chrono::steady_clock::now();
        cv::Rect box = PriorRegionOfInterest(h_prior, 12);  // in the prior's pixels
        if (h_prior.image_size != frame.image.size()) {
          const double k = static_cast<double>(frame.image.cols) / h_prior.image_size.width;
          box = cv::Rect(static_cast<int>(box.x * k), static_cast<int>(box.y * k),
                         static_cast<int>(std::ceil(box.width * k)),
                         static_cast<int>(std::ceil(box.height * k))) &
                cv::Rect(0, 0, frame.image.cols, frame.image.rows);
        }
        cv::Mat mask, bgd, fgd;
        cv::grabCut(frame.image, mask, box, bgd, fgd, 3, cv::GC_INIT_WITH_RECT);
        grab += Ms(t0);
        grab_fg_iou += iou((mask == cv::GC_FGD) | (mask == cv::GC_PR_FGD));
        ++grab_views;
      }
    }
    const double ours = (prior + feat + app_ms + cut) / views;
    fmt::print("{} {}x{}, {} views (1 thread{}; prior of {} samples), ms per view:\n",
               scenario_name, w, h, views,
               repeat > 1 ? fmt::format(", fastest of {} runs per stage", repeat) : "", po.samples);
    fmt::print(
        "  stagecap: {:.2f} = prior {:.2f} + features {:.2f} + appearance {:.2f} + graph "
        "cut {:.2f}   (foreground IoU {:.3f})\n",
        ours, prior / views, feat / views, app_ms / views, cut / views, our_fg_iou / views);
    fmt::print("  pixels per view: ROI {:.0f}, open spans {:.0f}, left to the cut {:.0f}\n",
               roi_px / views, open_px / views, free_px / views);
    if (grab_views > 0) {
      fmt::print("  grabCut:  {:.2f} (3 iterations from the prior's box; foreground IoU {:.3f})\n",
                 grab / grab_views, grab_fg_iou / grab_views);
      fmt::print("  ratio grabCut / stagecap: {:.2f}\n", (grab / grab_views) / ours);
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "bench_segmentation: {}\n", e.what());
    return 1;
  }
  return 0;
}
