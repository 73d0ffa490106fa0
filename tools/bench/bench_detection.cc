// bench_detection: BlazePose speed per view and frame (printed, never asserted).
//
//   build/bin/bench_detection --session DIR [--frames 60] [--threads 2]
//
// For each landmark variant (lite, full, heavy): ms per view per frame with
// ROI tracking (landmark model only, the ROI from the previous frame) and with
// the person detector on every frame (detector + landmark model), over the
// first camera of a session that shows the actor (e.g. `stagecap simulate
// --scenario stage_lights --out DIR`). Then the service's layout: one detector
// per view, all views in parallel threads (OpenCV single-threaded inside each),
// with ROI tracking: wall time per frameset of all views.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "detection/blazepose.h"
#include "io/session.h"

using namespace stagecap;

namespace {

double MedianMs(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : 1000 * v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"BlazePose speed benchmark"};
  std::string session_dir;
  int frames = 60, threads = 2, camera = 0;
  std::vector<std::string> models = {"lite", "full", "heavy"};
  app.add_option("--session", session_dir, "session with the actor in view")->required();
  app.add_option("--frames", frames, "frames per measurement")->capture_default_str();
  app.add_option("--threads", threads, "OpenCV threads")->capture_default_str();
  app.add_option("--camera", camera, "camera index")->capture_default_str();
  app.add_option("--models", models, "landmark variants")->capture_default_str();
  bool parallel = true;
  app.add_option("--parallel", parallel, "also time all views in parallel")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    SessionReader session(session_dir);
    std::vector<cv::Mat> images;
    for (int f = 0; f < frames && f < session.num_frames(); ++f) {
      images.push_back(session.ReadFrame(camera, f));
    }
    fmt::print("bench_detection: {} frames of camera {} ({}x{}), {} OpenCV threads\n",
               images.size(), camera, images[0].cols, images[0].rows, threads);
    fmt::print("{:<6} {:>16} {:>22} {:>14}\n", "model", "ROI tracking ms",
               "detector every frame ms", "found (track)");
    for (const auto& m : models) {
      BlazePoseOptions o = BlazePoseOptionsFor(ParseBlazePoseModel(m));
      o.num_threads = threads;
      BlazePoseDetector detector(o);
      auto measure = [&](bool every_frame, int* found) {
        ViewTracker view(detector);
        view.Detect({camera, 0, images[0], std::nullopt});  // warm-up
        std::vector<double> s;
        for (std::size_t f = 0; f < images.size(); ++f) {
          if (every_frame) view.Reset();
          const auto t0 = std::chrono::steady_clock::now();
          auto d = view.Detect({camera, static_cast<std::int64_t>(f), images[f], std::nullopt});
          s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
          if (found) *found += d.person_found;
        }
        return MedianMs(s);
      };
      int found = 0;
      const double track = measure(false, &found);
      const double every = measure(true, nullptr);
      fmt::print("{:<6} {:>16.1f} {:>22.1f} {:>10}/{}\n", m, track, every, found, images.size());
    }
    if (parallel) {
      const int views = static_cast<int>(session.cameras().size());
      std::vector<std::vector<cv::Mat>> frames(views);
      for (int c = 0; c < views; ++c) {
        for (int f = 0; f < static_cast<int>(std::min<std::size_t>(images.size(), 30)); ++f) {
          frames[c].push_back(session.ReadFrame(c, f));
        }
      }
      fmt::print(
          "all {} views in parallel threads, one detector each, ROI tracking, OpenCV 1 "
          "thread per detector:\n",
          views);
      fmt::print("{:<6} {:>20} {:>16}\n", "model", "ms per frameset", "views per s");
      for (const auto& m : models) {
        BlazePoseOptions o = BlazePoseOptionsFor(ParseBlazePoseModel(m));
        o.num_threads = 1;
        std::vector<std::unique_ptr<BlazePoseDetector>> detectors;
        for (int c = 0; c < views; ++c) detectors.push_back(std::make_unique<BlazePoseDetector>(o));
        auto run_view = [&](int c) {
          ViewTracker view(*detectors[c]);
          for (std::size_t f = 0; f < frames[c].size(); ++f) {
            view.Detect({c, static_cast<std::int64_t>(f), frames[c][f], std::nullopt});
          }
        };
        for (int c = 0; c < views; ++c) detectors[c]->Detect({c, 0, frames[c][0], std::nullopt});
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<std::thread> threads;
        for (int c = 0; c < views; ++c) threads.emplace_back(run_view, c);
        for (auto& t : threads) t.join();
        const double s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        const double n = static_cast<double>(frames[0].size());
        fmt::print("{:<6} {:>20.1f} {:>16.1f}\n", m, 1000 * s / n, views * n / s);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_detection: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
