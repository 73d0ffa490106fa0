// Tracking speed per method on 4 views (or the scenario's count) at the
// requested resolution: frames per second and the per-frame split into
// segmentation (summed over views and rounds), image SoG and optimisation.
// Frames are rendered in-process from a built-in scenario once and reused
// by every method, so rendering is not timed; the detections are the true
// 2D joints plus 2.5 px Gaussian noise (timing does not depend on their
// accuracy: the fits run a fixed number of iterations). Each method starts
// from the true pose of frame 0. oneTBB uses every core, as stagecap track
// does. Printed, never asserted.
//
//   build/bin/bench_tracking [--scenario stage_lights] [--size 640x480]
//                            [--frames 30] [--methods full,bt_det,bt,triangulate]
//                            [--views N]   (a ring of N cameras instead of the scenario's)
#include <chrono>
#include <random>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <sys/resource.h>

#include "core/malloc_tuning.h"
#include "bench_util.h"
#include "sim/simulator.h"
#include "tracking/tracker.h"
#include "tracking/triangulate.h"
#include "core/random.h"

using namespace stagecap;

using bench::Ms;

namespace {

struct Frame {
  std::vector<cv::Mat> images;
  std::vector<ViewDetections> detections;
};

}  // namespace

// User + system CPU time of this process (all threads), s.
double ProcessCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

int main(int argc, char** argv) {
  stagecap::TuneMallocForFrames(/*frame_buffers=*/true);  // as the CLI: no page faults per frame
  CLI::App app{"bench_tracking: frames per second of each tracking method, split by stage"};
  std::string scenario_name = "stage_lights", size = "640x480",
              methods = "full,bt_det,bt,triangulate";
  int frames = 30, views = 0;
  app.add_option("--scenario", scenario_name)->capture_default_str();
  app.add_option("--views", views, "cameras on the ring (0 = the scenario's)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--size", size, "WxH")->capture_default_str();
  app.add_option("--frames", frames)->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--methods", methods, "comma-separated")->capture_default_str();
  double prior_scale = TrackerOptions{}.prior.resolution_scale;
  app.add_option("--prior-scale", prior_scale,
                 "full: resolution of the prior's label maps, fraction of the image's")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 1.0));
  int prior_samples = TrackerOptions{}.prior.samples;
  app.add_option("--prior-samples", prior_samples, "full: poses drawn for the prior")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  int sog_leaf_px = TrackerOptions{}.image_sog.min_size_px;
  app.add_option("--sog-leaf", sog_leaf_px, "smallest leaf of the image SoG (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  int cut_levels = TrackerOptions{}.segmenter.graph_cut.coarse_levels;
  app.add_option("--cut-levels", cut_levels, "full: coarse levels of the graph cut")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  int cut_band_px = TrackerOptions{}.segmenter.graph_cut.band_px;
  app.add_option("--cut-band", cut_band_px,
                 "full: half-width of the graph cut's full-resolution band (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  bool prior_antithetic = TrackerOptions{}.prior.antithetic;
  app.add_option("--prior-antithetic", prior_antithetic,
                 "full: the prior's poses in mirrored pairs (true/false)")
      ->capture_default_str();
  double prior_motion_gain = TrackerOptions{}.prior.motion_gain;
  app.add_option("--prior-motion-gain", prior_motion_gain,
                 "full: the prior's spread per unit of predicted change")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  double guided_motion_gain = TrackerOptions{}.guided_motion_gain;
  app.add_option("--guided-motion-gain", guided_motion_gain,
                 "full: the same where the prediction is fitted to detections")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  int guide_iterations = TrackerOptions{}.guide_iterations;
  app.add_option("--guide-iterations", guide_iterations,
                 "full: iterations of the detection-guided fit (0 = the fit's)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    Scenario sc = bench::LoadScenarioAtSize(scenario_name, size);
    if (views > 0) {
      if (!sc.cameras.calibration.empty())
        throw std::runtime_error("--views: scenario '" + scenario_name +
                                 "' has an explicit calibration, not a ring");
      sc.cameras.count = views;
    }
    const int w = sc.cameras.width, h = sc.cameras.height;
    const Simulator sim(sc);
    Actor actor = sim.actor();
    RefineActorSogForTracking(&actor);  // once, not timed per method
    const std::vector<Camera>& cams = sim.cameras();
    const int V = static_cast<int>(cams.size());
    std::mt19937_64 rng(1);
    std::normal_distribution<double> noise(0, 2.5);
    std::vector<Frame> data(frames);
    for (int f = 0; f < frames; ++f) {
      const auto joints = actor.skeleton.CanonicalPositions(
          actor.skeleton.ForwardKinematics(sim.PoseAt(f / sim.fps())));
      data[f].detections.resize(V);
      for (int c = 0; c < V; ++c) {
        data[f].images.push_back(sim.RenderSessionFrame(c, f, 1).image);
        for (int k = 0; k < kNumCanonicalJoints; ++k) {
          const auto uv = cams[c].Project(joints[k]);
          if (!uv) continue;
          data[f].detections[c].uv[k] = *uv + DrawVector<2>(noise, rng);
          data[f].detections[c].confidence[k] = 1;
        }
      }
    }
    fmt::print("{} {}x{}, {} views, {} frames, {} hardware threads; per frame:\n", scenario_name, w,
               h, V, frames, std::thread::hardware_concurrency());
    fmt::print("  {:<12} {:>9} {:>14} {:>11} {:>14} {:>7} {:>6}\n", "method", "fps", "segmentation",
               "image SoG", "optimisation", "rounds", "cores");
    std::stringstream list(methods);
    for (std::string name; std::getline(list, name, ',');) {
      if (name == "triangulate") {
        std::vector<JointFilter> filters(kNumCanonicalJoints);
        const auto t0 = std::chrono::steady_clock::now();
        for (const Frame& fr : data) {
          const auto tri = TriangulateFrame(cams, fr.detections);
          for (int k = 0; k < kNumCanonicalJoints; ++k)
            if (tri[k]) filters[k].Filter(tri[k]->p_world, 1 / sim.fps());
        }
        const double ms = Ms(t0) / frames;
        fmt::print("  {:<12} {:>9.1f} {:>14} {:>11} {:>11.3f} ms\n", name, 1000 / ms, "-", "-", ms);
        continue;
      }
      TrackerOptions o;
      o.prior.resolution_scale = prior_scale;
      o.prior.samples = prior_samples;
      o.prior.antithetic = prior_antithetic;
      o.segmenter.graph_cut.coarse_levels = cut_levels;
      o.image_sog.min_size_px = sog_leaf_px;
      o.segmenter.graph_cut.band_px = cut_band_px;
      o.prior.motion_gain = prior_motion_gain;
      o.guided_motion_gain = guided_motion_gain;
      o.guide_iterations = guide_iterations;
      o.method = ParseTrackingMethod(name);
      o.refine_sog = false;  // refined above
      PoseTracker tracker(actor, cams, o);
      tracker.Initialize(sim.PoseAt(0));
      double seg = 0, sog = 0, opt = 0, roi_px = 0, open_px = 0, cut_px = 0;
      int rounds = 0;
      const double cpu0 = ProcessCpuSeconds();
      const auto t0 = std::chrono::steady_clock::now();
      for (const Frame& fr : data) {
        const TrackerResult r = tracker.Track({fr.images, fr.detections});
        seg += r.ms_segmentation;
        sog += r.ms_image_sog;
        opt += r.ms_optimisation;
        rounds += r.rounds;
        roi_px += r.roi_pixels;
        open_px += r.open_pixels;
        cut_px += r.cut_pixels;
      }
      const double wall_ms = Ms(t0), ms = wall_ms / frames;
      // Cores busy on average: process CPU time over wall time (2 = both of 2 cores).
      const double cores = (ProcessCpuSeconds() - cpu0) * 1000 / wall_ms;
      fmt::print("  {:<12} {:>9.2f} {:>11.1f} ms {:>8.1f} ms {:>11.1f} ms {:>7.2f} {:>6.2f}\n",
                 name, 1000 / ms, seg / frames, sog / frames, opt / frames,
                 static_cast<double>(rounds) / frames, cores);
      if (roi_px > 0) {
        const double view_rounds = static_cast<double>(rounds) * cams.size();
        fmt::print(
            "  {:<12} pixels per view and round: ROI {:.0f}, open spans {:.0f}, left to the "
            "cut {:.0f}\n",
            "", roi_px / view_rounds, open_px / view_rounds, cut_px / view_rounds);
      }
    }
    fmt::print(
        "  (segmentation and image SoG are summed over views and rounds; views run in parallel, "
        "so they can exceed the frame time)\n");
  } catch (const std::exception& e) {
    fmt::print(stderr, "bench_tracking: {}\n", e.what());
    return 1;
  }
  return 0;
}
