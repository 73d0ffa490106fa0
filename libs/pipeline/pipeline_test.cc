#include "pipeline/pipeline.h"

#include <filesystem>
#include <iostream>
#include <mutex>
#include <thread>

#include <catch2/catch.hpp>

#include "detection/file_detector.h"
#include "io/session.h"
#include "sim/simulator.h"
#include "support/shared_data.h"

namespace stagecap {
namespace {

namespace fs = std::filesystem;

fs::path FixtureDir() { return testing::BinaryDir() / "test_fixtures/sim_switch"; }

bool FixturePresent() {
  if (fs::exists(FixtureDir() / "session.yaml")) return true;
  std::cout << "SKIPPED: the simulator fixture session is absent (run through ctest)\n";
  return false;
}

// Framesets made from a session's frames, as the replay cameras deliver them.
SyncedFrameset MakeFrameset(SessionReader& session, std::int64_t f) {
  SyncedFrameset fs;
  fs.sequence = f;
  fs.timestamp_ns = FrameTimestampNs(f, session.info().fps);
  for (int c = 0; c < static_cast<int>(session.cameras().size()); ++c) {
    auto buffer = std::make_shared<FrameBuffer>();
    buffer->image = session.ReadFrame(c, f);
    buffer->meta.camera = c;
    buffer->meta.frame_id = f;
    buffer->meta.host_timestamp_ns = MonotonicNowNs();
    fs.views.push_back(buffer);
    fs.status.push_back(ViewStatus::kPresent);
    fs.common_timestamp_ns.push_back(fs.timestamp_ns);
  }
  return fs;
}

// Every view of `fs` captured at host time t_ns.
void SetCaptureTime(SyncedFrameset& fs, TimestampNs t_ns) {
  for (FramePtr& v : fs.views) v->meta.host_timestamp_ns = t_ns;
}

// The live policy on a one-token graph (bt_det): a frameset that finds the
// token taken waits at most drop_after_ms.
PipelineOptions LiveDropOptions(double drop_after_ms) {
  PipelineOptions o;
  o.tracker.method = TrackingMethod::kBtDet;
  o.max_in_flight = 1;
  o.when_behind = WhenBehind::kDrop;
  o.drop_after_ms = drop_after_ms;
  return o;
}

CapturePipeline::DetectorFactory SessionDetectors(const fs::path& dir,
                                                  const std::vector<Camera>& cameras) {
  return [dir, cameras](int view) {
    std::vector<std::vector<PoseFrame>> per(cameras.size());
    per[view] = ReadPoseFile(dir / "detections" / (cameras[view].name + ".jsonl"));
    return std::make_unique<FileDetector>(std::move(per));
  };
}

TEST_CASE("the flow graph computes what the tracker computes, frame by frame, in order",
          "[pipeline]") {
  if (!FixturePresent()) return;
  SessionReader session(FixtureDir());
  const Actor actor = LoadActor(FixtureDir() / "actor/actor.yaml");
  const auto& cameras = session.cameras();
  const int frames = 12;
  PipelineOptions o;
  o.tracker.method = TrackingMethod::kBtDet;  // no segmentation: keeps the test short
  o.max_in_flight = 3;
  o.when_behind = WhenBehind::kWait;

  std::vector<PipelineOutput> outputs;
  std::mutex mutex;
  {
    CapturePipeline pipeline(actor, cameras, o, SessionDetectors(FixtureDir(), cameras),
                             [&](const PipelineOutput& out) {
                               std::lock_guard<std::mutex> lock(mutex);
                               outputs.push_back(out);
                             });
    for (int f = 0; f < frames; ++f) REQUIRE(pipeline.Submit(MakeFrameset(session, f), f));
    pipeline.Wait();
    const PipelineStats s = pipeline.stats();
    CHECK(s.accepted == frames);
    CHECK(s.dropped == 0);
    CHECK(s.completed == frames);
  }
  REQUIRE(outputs.size() == static_cast<size_t>(frames));

  // The same frames through PoseTracker directly.
  PoseTracker tracker(actor, cameras, o.tracker);
  FileDetector detector([&] {
    std::vector<fs::path> files;
    for (const Camera& c : cameras)
      files.push_back(FixtureDir() / "detections" / (c.name + ".jsonl"));
    return files;
  }());
  const std::vector<PoseFrame> gt = ReadPoseFile(FixtureDir() / "gt/joints3d.jsonl");
  double max_diff = 0, sum_err = 0;
  int n_err = 0;
  for (int f = 0; f < frames; ++f) {
    INFO("frame " << f);
    CHECK(outputs[f].frame == f);
    CHECK(outputs[f].state == (f == 0 ? TrackState::kInitialised : TrackState::kTracking));
    REQUIRE(outputs[f].dofs);
    TrackerInput in;
    for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
      in.images.push_back(session.ReadFrame(c, f));
      DetectionRequest req;
      req.camera = c;
      req.frame = f;
      in.detections.push_back(ToViewDetections(detector.Detect(req)));
    }
    const TrackerResult r = tracker.Track(in);
    max_diff = std::max(max_diff, (r.dofs - *outputs[f].dofs).cwiseAbs().maxCoeff());
    for (int k = 0; k < kNumCanonicalJoints; ++k) {
      const auto it = gt[f].joints.find(std::string(JointName(static_cast<CanonicalJoint>(k))));
      REQUIRE(it != gt[f].joints.end());
      sum_err += (outputs[f].canonical[k] - it->second).norm();
      ++n_err;
      CHECK(outputs[f].confidence[k] >= 0);
      CHECK(outputs[f].confidence[k] <= 1);
    }
  }
  CHECK(max_diff < 1e-9);
  // And it tracks: simulated detections (2 px noise) give a few cm.
  CHECK(sum_err / n_err < 0.06);
}

TEST_CASE("a pipeline that is behind drops whole framesets and accounts for every one",
          "[pipeline]") {
  if (!FixturePresent()) return;
  SessionReader session(FixtureDir());
  const Actor actor = LoadActor(FixtureDir() / "actor/actor.yaml");
  const auto& cameras = session.cameras();
  const PipelineOptions o = LiveDropOptions(/*drop_after_ms=*/0);  // drop at once
  std::vector<SyncedFrameset> sets;
  for (int f = 0; f < 20; ++f) sets.push_back(MakeFrameset(session, f));
  std::vector<std::int64_t> frames;
  std::mutex mutex;
  CapturePipeline pipeline(actor, cameras, o, SessionDetectors(FixtureDir(), cameras),
                           [&](const PipelineOutput& out) {
                             std::lock_guard<std::mutex> lock(mutex);
                             frames.push_back(out.frame);
                           });
  int accepted = 0;
  for (int f = 0; f < 20; ++f) accepted += pipeline.Submit(std::move(sets[f]), f);
  pipeline.Wait();
  const PipelineStats s = pipeline.stats();
  CHECK(s.submitted == 20);
  CHECK(s.accepted == accepted);
  CHECK(s.accepted + s.dropped == 20);
  CHECK(s.dropped > 0);  // 20 framesets offered at once, one token
  CHECK(s.completed == s.accepted);
  REQUIRE(static_cast<int>(frames.size()) == accepted);
  CHECK(std::is_sorted(frames.begin(), frames.end()));
  CHECK(frames.front() == 0);  // the first always finds the token
}

TEST_CASE("a burst of framesets is absorbed within drop_after_ms, not dropped", "[pipeline]") {
  if (!FixturePresent()) return;
  SessionReader session(FixtureDir());
  const Actor actor = LoadActor(FixtureDir() / "actor/actor.yaml");
  const auto& cameras = session.cameras();
  const PipelineOptions o = LiveDropOptions(60'000);  // far longer than the 6 framesets take
  std::vector<std::int64_t> frames;
  std::mutex mutex;
  CapturePipeline pipeline(actor, cameras, o, SessionDetectors(FixtureDir(), cameras),
                           [&](const PipelineOutput& out) {
                             std::lock_guard<std::mutex> lock(mutex);
                             frames.push_back(out.frame);
                           });
  // Released together, as the synchronizer does when a camera is declared
  // lost: captured a period apart (0.2 fps: a tracker that keeps up even on
  // a loaded machine or under ThreadSanitizer), held back, released at once.
  std::vector<SyncedFrameset> sets;
  const TimestampNs released = MonotonicNowNs();
  for (int f = 0; f < 6; ++f) {
    sets.push_back(MakeFrameset(session, f));
    sets.back().emitted_host_ns = released;
    SetCaptureTime(sets.back(), released - (6 - f) * 5'000'000'000LL);
  }
  for (int f = 0; f < 6; ++f) CHECK(pipeline.Submit(std::move(sets[f]), f));
  pipeline.Wait();
  const PipelineStats s = pipeline.stats();
  CHECK(s.dropped == 0);
  CHECK(s.accepted == 6);
  CHECK(frames == std::vector<std::int64_t>{0, 1, 2, 3, 4, 5});
}

TEST_CASE("a tracker behind for good drops at once instead of waiting drop_after_ms",
          "[pipeline]") {
  if (!FixturePresent()) return;
  SessionReader session(FixtureDir());
  const Actor actor = LoadActor(FixtureDir() / "actor/actor.yaml");
  const auto& cameras = session.cameras();
  const PipelineOptions o = LiveDropOptions(60'000);  // a burst would wait this long for a token
  CapturePipeline pipeline(actor, cameras, o, SessionDetectors(FixtureDir(), cameras),
                           [](const PipelineOutput&) {});
  // Captured 1 ms apart (1000 fps): far faster than any tracker, so once it
  // has tracked a frameset it is behind for good, and waiting for a token
  // would only add latency: framesets that find none are dropped.
  // Read first, then submitted back to back (decoding is not what is timed).
  const TimestampNs t0 = MonotonicNowNs();
  std::vector<SyncedFrameset> sets;
  for (int f = 0; f < 12; ++f) {
    sets.push_back(MakeFrameset(session, f));
    SetCaptureTime(sets.back(), t0 + f * 1'000'000LL);
  }
  int accepted = 0;
  for (int f = 0; f < 12; ++f) {
    sets[f].emitted_host_ns = MonotonicNowNs();
    accepted += pipeline.Submit(std::move(sets[f]), f);
  }
  pipeline.Wait();
  const PipelineStats s = pipeline.stats();
  CHECK(s.accepted == accepted);
  CHECK(s.dropped == 12 - accepted);
  CHECK(s.dropped > 0);  // with drop_after_ms alone every one would have waited its turn
  CHECK(s.completed == accepted);
}

TEST_CASE("missing views and a track that cannot start give outputs, not silence", "[pipeline]") {
  if (!FixturePresent()) return;
  SessionReader session(FixtureDir());
  const Actor actor = LoadActor(FixtureDir() / "actor/actor.yaml");
  const auto& cameras = session.cameras();
  PipelineOptions o;
  o.tracker.method = TrackingMethod::kBtDet;
  o.when_behind = WhenBehind::kWait;
  std::vector<PipelineOutput> outputs;
  std::mutex mutex;
  CapturePipeline pipeline(actor, cameras, o, /*detectors=*/{}, [&](const PipelineOutput& out) {
    std::lock_guard<std::mutex> lock(mutex);
    outputs.push_back(out);
  });
  for (int f = 0; f < 3; ++f) {
    SyncedFrameset fs = MakeFrameset(session, f);
    fs.views[1].reset();
    fs.status[1] = ViewStatus::kLost;
    REQUIRE(pipeline.Submit(std::move(fs), f));
  }
  pipeline.Wait();
  REQUIRE(outputs.size() == 3);
  for (const PipelineOutput& out : outputs) {
    CHECK(out.state == TrackState::kSearching);  // no detections: cannot initialise
    CHECK_FALSE(out.message.empty());
    CHECK_FALSE(out.dofs.has_value());
    REQUIRE(out.views.size() == cameras.size());
    CHECK(out.views[1].status == ViewStatus::kLost);
    CHECK(out.views[0].status == ViewStatus::kPresent);
  }
  CHECK(pipeline.stats().searching == 3);
}

// A detector slower than its budget runs every k-th frame; the frames in
// between reuse its last detection with a lower confidence.
TEST_CASE("a slow detector is scheduled every k-th frame and its result reused", "[pipeline]") {
  if (!FixturePresent()) return;
  SessionReader session(FixtureDir());
  const Actor actor = LoadActor(FixtureDir() / "actor/actor.yaml");
  const auto& cameras = session.cameras();
  struct Slow : JointDetector {
    std::unique_ptr<JointDetector> inner;
    std::atomic<int>* calls;
    JointDetection Detect(const DetectionRequest& r) override {
      ++*calls;
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
      return inner->Detect(r);
    }
    std::string Name() const override { return "slow"; }
  };
  std::atomic<int> calls{0};
  const auto files = SessionDetectors(FixtureDir(), cameras);
  PipelineOptions o;
  o.tracker.method = TrackingMethod::kBtDet;
  o.when_behind = WhenBehind::kWait;
  o.detection_budget_ms = 10;  // a third of what the detector takes
  std::vector<PipelineOutput> outputs;
  std::int64_t reused = 0;
  std::mutex mutex;
  {
    CapturePipeline pipeline(
        actor, cameras, o,
        [&](int v) {
          auto s = std::make_unique<Slow>();
          s->inner = files(v);
          s->calls = &calls;
          return s;
        },
        [&](const PipelineOutput& out) {
          std::lock_guard<std::mutex> lock(mutex);
          outputs.push_back(out);
        });
    for (int f = 0; f < 18; ++f) REQUIRE(pipeline.Submit(MakeFrameset(session, f), f));
    pipeline.Wait();
    const PipelineStats s = pipeline.stats();
    const int views = static_cast<int>(cameras.size());
    CHECK(s.detector_runs == calls.load());
    CHECK(s.detector_runs + s.detections_reused == 18 * views);
    CHECK(s.detector_runs < 18 * views / 2);  // stride ~3 after the first runs
    CHECK(s.detections_reused > 0);
    reused = s.detections_reused;
  }
  REQUIRE(outputs.size() == 18);
  int reused_views = 0;
  for (const PipelineOutput& out : outputs) {
    CHECK(out.state != TrackState::kSearching);  // every frame has (possibly reused) detections
    for (const PipelineViewOutput& v : out.views) {
      CHECK(v.detected_joints > 0);
      // 0: detected on this frame; a reused one is at most max_stride old.
      CHECK(v.detection_age >= 0);
      CHECK(v.detection_age < o.detection_max_stride);
      reused_views += v.detection_age > 0;
    }
  }
  CHECK(outputs[0].views[0].detection_age == 0);
  CHECK(reused_views == reused);  // the outputs report what the pipeline counted
}

}  // namespace
}  // namespace stagecap
