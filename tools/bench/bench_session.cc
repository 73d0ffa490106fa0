// Session read speed: framesets per second through ReplayReader (all cameras
// decoded), sequentially and with random access. Printed, never asserted.
//
//   build/bin/bench_session SESSION_DIR
#include <chrono>
#include <random>

#include <fmt/format.h>

#include "io/replay.h"

using namespace stagecap;

int main(int argc, char** argv) {
  if (argc != 2) {
    fmt::print(stderr, "usage: bench_session SESSION_DIR\n");
    return 2;
  }
  try {
    ReplayReader replay(argv[1]);
    const auto& cams = replay.session().cameras();
    const auto t0 = std::chrono::steady_clock::now();
    std::int64_t n = 0;
    while (replay.Next()) ++n;
    const double seq = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::mt19937 rng(1);
    std::uniform_int_distribution<std::int64_t> pick(0, replay.session().num_frames() - 1);
    const int random_reads = 30;
    const auto t1 = std::chrono::steady_clock::now();
    for (int i = 0; i < random_reads; ++i) {
      replay.Seek(pick(rng));
      replay.Next();
    }
    const double rnd = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
    fmt::print("{}: {} cameras {}x{}, codec {}\n", argv[1], cams.size(), cams[0].width,
               cams[0].height, VideoCodecName(replay.session().info().codec));
    fmt::print("sequential: {} framesets in {:.2f} s = {:.1f} framesets/s\n", n, seq, n / seq);
    fmt::print("random access: {:.1f} framesets/s\n", random_reads / rnd);
  } catch (const std::exception& e) {
    fmt::print(stderr, "bench_session: {}\n", e.what());
    return 1;
  }
  return 0;
}
