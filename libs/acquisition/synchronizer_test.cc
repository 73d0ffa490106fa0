// Synchronizer against a simulated studio with a known ground truth: every
// frame carries its true exposure index; framesets must group exactly those.
#include "acquisition/synchronizer.h"

#include <algorithm>
#include <map>
#include <random>
#include <set>

#include <catch2/catch.hpp>

namespace stagecap {
namespace {

struct SimFrame {
  int camera;
  std::int64_t truth;  // exposure index
  FrameMetadata meta;
};

struct Studio {
  int num_cameras = 4;
  double fps = 30;
  int num_frames = 300;
  double drop_rate = 0.0;
  double jitter_ms = 0.0;     // added host latency, uniform in [0, jitter_ms]
  double phase_ms = 3.0;      // per-camera exposure phase, uniform in [-phase_ms, phase_ms]
  double drift_ppm = 0.0;     // device clock rate error, +- per camera
  bool device_clocks = true;  // cameras timestamp on their own clocks
  bool clean_start = false;   // first exposure: never dropped, no jitter (armed cameras)
  std::uint32_t seed = 7;
};

// Frames in host arrival order (what the synchronizer would see).
std::vector<SimFrame> Simulate(const Studio& s) {
  std::mt19937 rng(s.seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<SimFrame> frames;
  const double period_ns = 1e9 / s.fps;
  for (int c = 0; c < s.num_cameras; ++c) {
    const double phase_ns = (2 * u(rng) - 1) * s.phase_ms * 1e6;
    const double offset_ns = (c + 1) * 1234.5e9 * (c % 2 ? -1 : 1);  // far apart clocks
    const double rate = 1 + (c % 2 ? -1 : 1) * s.drift_ppm * 1e-6;
    const std::int64_t first_id = 1000 * c + 5;
    for (int k = 0; k < s.num_frames; ++k) {
      const bool clean = s.clean_start && k == 0;
      if (!clean && u(rng) < s.drop_rate) continue;
      const double true_ns = 1e9 + k * period_ns + phase_ns;
      SimFrame f;
      f.camera = c;
      f.truth = k;
      f.meta.camera = c;
      f.meta.frame_id = first_id + k;
      f.meta.device_timestamp_ns =
          s.device_clocks ? static_cast<TimestampNs>(true_ns * rate + offset_ns + 5e12) : 0;
      f.meta.host_timestamp_ns =
          static_cast<TimestampNs>(true_ns + 2e6 + (clean ? 0 : u(rng) * s.jitter_ms * 1e6));
      frames.push_back(f);
    }
  }
  std::stable_sort(frames.begin(), frames.end(), [](const SimFrame& a, const SimFrame& b) {
    return a.meta.host_timestamp_ns < b.meta.host_timestamp_ns;
  });
  return frames;
}

// One frame as a camera hands it over (device_ns 0: no device clock).
std::shared_ptr<FrameBuffer> TestFrame(int camera, std::int64_t frame_id, TimestampNs device_ns,
                                       TimestampNs host_ns) {
  auto f = std::make_shared<FrameBuffer>();
  f->meta.camera = camera;
  f->meta.frame_id = frame_id;
  f->meta.device_timestamp_ns = device_ns;
  f->meta.host_timestamp_ns = host_ns;
  return f;
}

struct Result {
  std::vector<SyncedFrameset> sets;
  SynchronizerStats stats;
};

// Pushes the frames with the test clock at each frame's arrival time and pops
// everything (the queue is large enough that nothing is dropped).
Result Run(const std::vector<SimFrame>& frames, SynchronizerOptions options, int num_cameras,
           std::map<const FrameBuffer*, std::int64_t>* truth_of) {
  TimestampNs now = 0;
  options.queue_capacity = 100000;
  Synchronizer sync(num_cameras, options, [&] { return now; });
  std::vector<std::shared_ptr<FrameBuffer>> keep;
  Result r;
  for (const SimFrame& f : frames) {
    now = f.meta.host_timestamp_ns;
    auto buf = std::make_shared<FrameBuffer>();
    buf->meta = f.meta;
    (*truth_of)[buf.get()] = f.truth;
    keep.push_back(buf);
    sync.Push(buf);
  }
  sync.Flush();
  while (auto fs = sync.Pop(0)) r.sets.push_back(std::move(*fs));
  r.stats = sync.stats();
  return r;
}

// Every frameset holds views of one exposure; every frame is in exactly one
// frameset; a camera's view is missing exactly when it dropped that exposure.
void CheckAgainstTruth(const std::vector<SimFrame>& frames, const Result& r, int num_cameras,
                       const std::map<const FrameBuffer*, std::int64_t>& truth_of) {
  std::set<std::pair<int, std::int64_t>> delivered;
  for (const auto& f : frames) delivered.insert({f.camera, f.truth});
  std::set<std::int64_t> truths;
  for (const auto& f : frames) truths.insert(f.truth);
  std::map<int, std::int64_t> first;  // a camera joins with its first frame
  for (const auto& f : frames)
    if (!first.count(f.camera) || f.truth < first[f.camera]) first[f.camera] = f.truth;

  std::set<std::pair<int, std::int64_t>> seen;
  std::int64_t prev_truth = -1;
  int wrong = 0;
  for (const auto& fs : r.sets) {
    std::int64_t k = -1;
    for (int c = 0; c < num_cameras; ++c) {
      if (!fs.views[c]) continue;
      const std::int64_t t = truth_of.at(fs.views[c].get());
      if (k < 0) k = t;
      if (t != k) ++wrong;
      seen.insert({c, t});
    }
    REQUIRE(k >= 0);
    CHECK(k > prev_truth);  // in time order
    prev_truth = k;
    for (int c = 0; c < num_cameras; ++c) {
      const bool has = delivered.count({c, k}) > 0;
      CHECK((fs.status[c] == ViewStatus::kPresent) == has);
      if (!has) CHECK(fs.status[c] == (k < first[c] ? ViewStatus::kLost : ViewStatus::kMissing));
    }
  }
  CHECK(wrong == 0);
  CHECK(seen == delivered);
  CHECK(r.sets.size() == truths.size());
}

TEST_CASE("timestamp sync groups jittered, offset, drifting cameras like the ground truth") {
  Studio s;
  s.jitter_ms = 6;
  s.drift_ppm = 50;
  s.drop_rate = 0.03;
  const auto frames = Simulate(s);
  SynchronizerOptions o;
  o.fps = s.fps;
  std::map<const FrameBuffer*, std::int64_t> truth_of;
  const Result r = Run(frames, o, s.num_cameras, &truth_of);
  CheckAgainstTruth(frames, r, s.num_cameras, truth_of);
  CHECK(r.stats.incomplete > 0);  // drops made some sets incomplete
  CHECK(r.stats.incomplete + r.stats.complete == r.stats.emitted);
  // Offsets were found: host - device ~ -(offset + 5e12) within the latency.
  for (int c = 0; c < s.num_cameras; ++c) CHECK(r.stats.cameras[c].offset_ns != 0);
}

TEST_CASE("without offset estimation, far-apart device clocks cannot be grouped") {
  // The check the estimator is needed for: the same studio with the
  // estimator off groups nothing together.
  Studio s;
  s.num_frames = 30;
  const auto frames = Simulate(s);
  SynchronizerOptions o;
  o.fps = s.fps;
  o.estimate_clock_offsets = false;
  std::map<const FrameBuffer*, std::int64_t> truth_of;
  const Result r = Run(frames, o, s.num_cameras, &truth_of);
  for (const auto& fs : r.sets) CHECK(fs.num_present() == 1);
}

TEST_CASE("host-timestamp cameras (no device clock) are grouped by arrival time") {
  Studio s;
  s.device_clocks = false;
  s.jitter_ms = 4;
  s.drop_rate = 0.05;
  s.seed = 11;
  const auto frames = Simulate(s);
  SynchronizerOptions o;
  o.fps = s.fps;
  std::map<const FrameBuffer*, std::int64_t> truth_of;
  const Result r = Run(frames, o, s.num_cameras, &truth_of);
  CheckAgainstTruth(frames, r, s.num_cameras, truth_of);
}

TEST_CASE("frame-id sync matches triggered cameras despite timestamp jitter beyond tolerance") {
  Studio s;
  s.phase_ms = 0;           // hardware trigger: simultaneous exposures
  s.jitter_ms = 25;         // host latency jitter larger than half a period
  s.device_clocks = false;  // only host timestamps: timestamp matching would fail
  s.drop_rate = 0.02;
  s.clean_start = true;  // the anchors: each camera's first frame (documented precondition)
  s.seed = 3;
  auto frames = Simulate(s);
  SynchronizerOptions o;
  o.fps = s.fps;
  o.policy = SyncPolicy::kFrameId;
  o.deadline_periods = 10;
  std::map<const FrameBuffer*, std::int64_t> truth_of;
  const Result r = Run(frames, o, s.num_cameras, &truth_of);
  CheckAgainstTruth(frames, r, s.num_cameras, truth_of);

  // The same frames matched by timestamp go wrong somewhere (without frame
  // ids: with them, the timestamp policy keeps a camera's frames that follow
  // on in consecutive slots, which absorbs most of this jitter).
  SynchronizerOptions ts = o;
  ts.policy = SyncPolicy::kTimestamp;
  std::vector<SimFrame> no_ids = frames;
  for (SimFrame& f : no_ids) f.meta.frame_id = 0;
  std::map<const FrameBuffer*, std::int64_t> truth2;
  const Result r2 = Run(no_ids, ts, s.num_cameras, &truth2);
  int mixed = 0;
  for (const auto& fs : r2.sets) {
    std::set<std::int64_t> ks;
    for (const auto& v : fs.views)
      if (v) ks.insert(truth2.at(v.get()));
    mixed += ks.size() > 1;
  }
  CHECK((mixed > 0 || r2.sets.size() != r.sets.size()));
}

TEST_CASE("a silent camera: framesets go out at the deadline marked missing, then lost") {
  TimestampNs now = 0;
  SynchronizerOptions o;
  o.fps = 100;  // 10 ms period
  o.deadline_periods = 3;
  Synchronizer sync(2, o, [&] { return now; });
  auto push = [&](int cam, std::int64_t id, TimestampNs t) {
    now = t;
    sync.Push(TestFrame(cam, id, 0, t));
  };
  push(0, 0, 1'000'000'000);
  push(1, 0, 1'000'500'000);
  auto fs = sync.Pop(0);
  REQUIRE(fs);
  CHECK(fs->complete());
  // Camera 1 goes silent.
  push(0, 1, 1'010'000'000);
  CHECK_FALSE(sync.Pop(0));  // waits for camera 1 until the deadline
  now = 1'010'000'000 + 29'000'000;
  CHECK_FALSE(sync.Pop(0));
  now = 1'010'000'000 + 30'000'000;
  fs = sync.Pop(0);
  REQUIRE(fs);
  CHECK(fs->status[0] == ViewStatus::kPresent);
  CHECK(fs->status[1] == ViewStatus::kMissing);
  // Marked inactive: the next frameset goes out at once, camera 1 lost.
  sync.SetCameraActive(1, false);
  push(0, 2, 1'050'000'000);
  fs = sync.Pop(0);
  REQUIRE(fs);
  CHECK(fs->status[1] == ViewStatus::kLost);
  // Rejoins with a new clock: its frames are matched again.
  sync.SetCameraActive(1, true);
  push(0, 3, 1'060'000'000);
  push(1, 0, 1'060'300'000);
  fs = sync.Pop(0);
  REQUIRE(fs);
  CHECK(fs->complete());
  CHECK(sync.stats().complete == 2);
  CHECK(sync.stats().incomplete == 2);
}

TEST_CASE("a frame stamped late keeps its slot when its frame id follows on") {
  // Camera 1 stamps frames on a host thread: frame 5's timestamp is 0.7 of a
  // period late (its thread woke late), frame 6 is on time again.
  auto run = [](bool consecutive_ids) {
    TimestampNs now = 0;
    SynchronizerOptions o;
    o.fps = 100;  // 10 ms period
    o.queue_capacity = 32;
    Synchronizer sync(2, o, [&] { return now; });
    auto push = [&](int cam, std::int64_t k, TimestampNs late_ns) {
      // Even ids only: a counter that does not count frames.
      const std::int64_t id = consecutive_ids ? 100 + k : 100 + 2 * k;
      now = 1'000'000'000 + k * 10'000'000 + late_ns + 1'000'000;
      sync.Push(TestFrame(cam, id, 7'000'000'000 + k * 10'000'000 + late_ns, now));
    };
    for (std::int64_t k = 0; k < 10; ++k) {
      push(0, k, 0);
      push(1, k, k == 5 ? 7'000'000 : 0);
    }
    sync.Flush();
    int complete = 0, total = 0;
    while (auto fs = sync.Pop(0)) complete += fs->complete(), ++total;
    return std::make_pair(complete, total);
  };
  const auto [complete, total] = run(true);
  CHECK(total == 10);
  CHECK(complete == 10);
  // Without a usable frame counter the late frame takes the next slot and its
  // own frameset goes out without it.
  const auto [complete_ts, total_ts] = run(false);
  CHECK(complete_ts < 10);
  CHECK(total_ts >= 10);
}

TEST_CASE("slots a camera delivered no frame for are counted as skipped") {
  TimestampNs now = 0;
  SynchronizerOptions o;
  o.fps = 100;
  o.queue_capacity = 32;
  Synchronizer sync(2, o, [&] { return now; });
  for (std::int64_t k = 0; k < 10; ++k) {
    for (int cam = 0; cam < 2; ++cam) {
      if (cam == 1 && (k == 3 || k == 6 || k == 7)) continue;  // camera 1 drops three
      // The camera's counter counts the dropped ones too.
      now = 1'000'000'000 + k * 10'000'000 + 500'000;
      sync.Push(TestFrame(cam, 1 + k, 3'000'000'000 + k * 10'000'000, now));
    }
  }
  sync.Flush();
  int missing = 0;
  while (auto fs = sync.Pop(0)) missing += fs->status[1] == ViewStatus::kMissing;
  CHECK(missing == 3);
  CHECK(sync.stats().cameras[1].skipped == 3);
  CHECK(sync.stats().cameras[0].skipped == 0);
}

TEST_CASE("shared frame ids: a replay camera whose first frame is late stays in step") {
  // A replayed session: every camera numbers frame k alike and carries the
  // recorded (common) timestamp; camera 2 delivers its first frame after
  // frameset 0 went out at the deadline (a decoder stalled under load).
  auto run = [](bool shared) {
    TimestampNs now = 0;
    SynchronizerOptions o;
    o.fps = 100;  // 10 ms period
    o.policy = SyncPolicy::kFrameId;
    o.estimate_clock_offsets = false;
    o.deadline_periods = 3;
    o.shared_frame_ids = shared;
    Synchronizer sync(3, o, [&] { return now; });
    auto push = [&](int cam, std::int64_t id) {
      sync.Push(TestFrame(cam, id, 1'000'000'000 + id * 10'000'000, now));
    };
    now = 5'000'000'000;
    push(0, 0);
    push(1, 0);
    now += 40'000'000;  // past frameset 0's deadline
    sync.Poll();
    for (std::int64_t id = 0; id < 5; ++id) {
      if (id > 0) push(0, id), push(1, id);
      push(2, id);
      now += 10'000'000;
    }
    sync.Flush();
    std::vector<SyncedFrameset> sets;
    while (auto fs = sync.Pop(0)) sets.push_back(std::move(*fs));
    return std::make_pair(sets, sync.stats());
  };
  const auto [sets, stats] = run(true);
  REQUIRE(sets.size() == 5);
  CHECK(sets[0].views[2] == nullptr);  // not delivered yet: kLost
  CHECK(stats.cameras[2].late == 1);  // its frame 0: after frameset 0 went out
  for (std::size_t i = 1; i < sets.size(); ++i) {
    REQUIRE(sets[i].complete());
    for (int c = 0; c < 3; ++c)
      CHECK(sets[i].views[c]->meta.frame_id == static_cast<std::int64_t>(i));
  }
  // Anchored on its own, camera 2 runs a slot behind: mixed framesets.
  const auto [own, own_stats] = run(false);
  CHECK(own.size() == 6);
  CHECK(own[1].views[2]->meta.frame_id == 0);
  CHECK(own[1].views[0]->meta.frame_id == 1);
}

TEST_CASE("overload drops the oldest framesets and counts them") {
  TimestampNs now = 0;
  SynchronizerOptions o;
  o.fps = 100;
  o.queue_capacity = 3;
  Synchronizer sync(1, o, [&] { return now; });
  for (int i = 0; i < 10; ++i) {
    auto f = std::make_shared<FrameBuffer>();
    f->meta.camera = 0;
    f->meta.frame_id = i;
    f->meta.host_timestamp_ns = now = 1'000'000'000 + i * 10'000'000LL;
    sync.Push(f);
  }
  const auto st = sync.stats();
  CHECK(st.emitted == 10);
  CHECK(st.dropped_overload == 7);
  std::vector<std::int64_t> ids;
  while (auto fs = sync.Pop(0)) ids.push_back(fs->views[0]->meta.frame_id);
  CHECK(ids == std::vector<std::int64_t>{7, 8, 9});
}

TEST_CASE("a frame for a frameset already given up on is late and counted") {
  TimestampNs now = 0;
  SynchronizerOptions o;
  o.fps = 100;
  o.deadline_periods = 3;
  Synchronizer sync(2, o, [&] { return now; });
  auto push = [&](int cam, TimestampNs t) {
    auto f = std::make_shared<FrameBuffer>();
    f->meta.camera = cam;
    f->meta.host_timestamp_ns = now = t;
    sync.Push(f);
  };
  push(0, 1'000'000'000);
  push(1, 1'000'500'000);
  REQUIRE(sync.Pop(0));  // complete
  push(0, 1'010'000'000);
  now += 31'000'000;  // past the 3-period deadline
  auto fs = sync.Pop(0);
  REQUIRE(fs);
  CHECK(fs->status[1] == ViewStatus::kMissing);
  push(1, 1'010'500'000);  // camera 1's view of that exposure, too late
  CHECK(sync.stats().cameras[1].late == 1);
  CHECK_FALSE(sync.Pop(0));
}

TEST_CASE("free-running cameras spread over a whole period are grouped without splits") {
  // Phases 0, 0.3, 0.6 and 0.9 periods: nearest-timestamp matching against one
  // reference would split these; per-camera phase tracking groups them.
  TimestampNs now = 0;
  SynchronizerOptions o;
  o.fps = 30;
  o.queue_capacity = 10000;
  Synchronizer sync(4, o, [&] { return now; });
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> jitter(0, 3e6);
  const double period = 1e9 / 30;
  struct F {
    int cam;
    TimestampNs t;
  };
  std::vector<F> frames;
  for (int k = 0; k < 600; ++k)
    for (int c = 0; c < 4; ++c) {
      // Camera 3 runs 0.1% fast: it gains a whole period over 1000 frames.
      const double rate = c == 3 ? 1.001 : 1.0;
      frames.push_back(
          {c, static_cast<TimestampNs>(1e9 + (k / rate + 0.3 * c) * period + jitter(rng))});
    }
  std::sort(frames.begin(), frames.end(), [](const F& a, const F& b) { return a.t < b.t; });
  for (const F& f : frames) {
    auto b = std::make_shared<FrameBuffer>();
    b->meta.camera = f.cam;
    b->meta.host_timestamp_ns = now = f.t;
    sync.Push(b);
  }
  sync.Flush();
  int sets = 0, complete = 0;
  std::vector<int> views(4, 0);
  while (auto fs = sync.Pop(0)) {
    ++sets;
    complete += fs->complete();
    for (int c = 0; c < 4; ++c) views[c] += fs->views[c] != nullptr;
  }
  CHECK(views == std::vector<int>{600, 600, 600, 600});  // every frame in a frameset
  // Camera 3 (0.9 periods late, i.e. 0.1 early: ambiguous) may start one slot
  // off, and it gains 0.6 of a period over the run: at most one slip. Each
  // costs one frameset it is missing from and one with only it.
  CHECK(complete >= 596);
  CHECK(sets <= 602);
  CHECK(sync.stats().cameras[3].late == 0);
}

}  // namespace
}  // namespace stagecap

namespace stagecap {
namespace {
TEST_CASE("frame-id sync unwraps 16-bit GigE Vision block ids (65535 -> 1)") {
  TimestampNs now = 0;
  SynchronizerOptions o;
  o.fps = 100;
  o.policy = SyncPolicy::kFrameId;
  Synchronizer sync(2, o, [&] { return now; });
  int complete = 0, total = 0;
  for (int k = 0; k < 12; ++k) {
    for (int c = 0; c < 2; ++c) {
      auto f = std::make_shared<FrameBuffer>();
      f->meta.camera = c;
      std::int64_t id = c == 0 ? 65530 + k : 10 + k;
      if (id > 65535) id -= 65535;  // 65536 -> 1
      f->meta.frame_id = id;
      // Large jitter: only the ids can group these.
      f->meta.host_timestamp_ns = now =
          1'000'000'000 + k * 10'000'000LL + c * 4'000'000 + (k % 3 == 0 && k > 0 ? 8'000'000 : 0);
      sync.Push(f);
    }
    while (auto fs = sync.Pop(0)) {
      ++total;
      complete += fs->complete();
    }
  }
  sync.Flush();
  while (auto fs = sync.Pop(0)) ++total, complete += fs->complete();
  CHECK(total == 12);
  CHECK(complete == 12);
}
}  // namespace
}  // namespace stagecap
