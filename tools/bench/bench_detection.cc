// bench_detection: BlazePose speed per view and frame (printed, never asserted).
//
//   build/bin/bench_detection --session DIR [--frames 60] [--threads 2]
//
// For each landmark variant (lite, full, heavy): ms per view per frame with
// ROI tracking (landmark model only, the ROI from the previous frame) and with
// the person detector on every frame (detector + landmark model), over the
// first camera of a session that shows the actor (e.g. `stagecap simulate
// --scenario stage_lights --out DIR`). Also the bare network times.
#include <algorithm>
#include <chrono>
#include <cstdio>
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
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_detection: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
