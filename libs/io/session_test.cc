#include "io/session.h"

#include <fstream>

#include <catch2/catch.hpp>

#include "core/camera_ring.h"
#include "support/shared_data.h"

namespace stagecap {
namespace {

struct Written {
  std::filesystem::path dir;
  std::vector<std::vector<cv::Mat>> frames, labels;
};

Written WriteSession(const std::string& name, int num_frames = 8) {
  Written w;
  w.dir = testing::MakeTempDir(name);
  CameraRingOptions ring;
  ring.num_cameras = 2;
  ring.width = 160;
  ring.height = 120;
  const auto cams = MakeCameraRing(ring);
  SessionInfo info;
  info.name = name;
  info.fps = 30;
  info.has_gt = true;
  info.has_detections = true;
  info.provenance["generator"] = "session_test";
  SessionWriter writer(w.dir, info, cams);
  cv::RNG rng(3);
  w.frames.resize(2);
  w.labels.resize(2);
  for (int f = 0; f < num_frames; ++f) {
    PoseFrame gt{f, FrameTimestampNs(f, 30), {{"neck", Eigen::Vector3d(0.1 * f, 0, 1.5)}}};
    writer.WriteGroundTruth3d(gt);
    for (int c = 0; c < 2; ++c) {
      cv::Mat img(120, 160, CV_8UC3), lab(120, 160, CV_8U);
      rng.fill(img, cv::RNG::UNIFORM, 0, 256);
      rng.fill(lab, cv::RNG::UNIFORM, 0, 6);
      writer.WriteFrame(c, f, FrameTimestampNs(f, 30) + 1000 * c, img);
      writer.WriteLabels(c, lab);
      writer.WriteGroundTruth2d(
          c, {f, FrameTimestampNs(f, 30), {{"neck", Eigen::Vector3d(80 + f, 60, 1)}}});
      if (f % 2 == 0)
        writer.WriteDetections(
            c, {f, FrameTimestampNs(f, 30), {{"neck", Eigen::Vector3d(81 + f, 60, 0.9)}}});
      w.frames[c].push_back(img);
      w.labels[c].push_back(lab);
    }
  }
  writer.Close();
  return w;
}

TEST_CASE("sessions round trip bit-identical frames, labels and ground truth") {
  const Written w = WriteSession("session_round_trip");
  SessionReader r(w.dir);
  CHECK(r.num_frames() == 8);
  CHECK(r.info().fps == 30);
  CHECK(r.info().provenance.at("generator") == "session_test");
  REQUIRE(r.cameras().size() == 2);
  CHECK(r.cameras()[1].name == "cam_02");
  for (int c = 0; c < 2; ++c) {
    for (int f = 0; f < 8; ++f) {
      CHECK(cv::norm(r.ReadFrame(c, f), w.frames[c][f], cv::NORM_INF) == 0);
      CHECK(cv::norm(r.ReadLabels(c, f), w.labels[c][f], cv::NORM_INF) == 0);
    }
    CHECK(r.index(c)[3].timestamp_ns == FrameTimestampNs(3, 30) + 1000 * c);
    CHECK(r.index(c)[3].status == FrameStatus::kOk);
  }
  // Random access: backwards and jumps.
  CHECK(cv::norm(r.ReadFrame(1, 6), w.frames[1][6], cv::NORM_INF) == 0);
  CHECK(cv::norm(r.ReadFrame(1, 2), w.frames[1][2], cv::NORM_INF) == 0);
  CHECK(cv::norm(r.ReadFrame(0, 7), w.frames[0][7], cv::NORM_INF) == 0);
  CHECK((r.GroundTruth3d()[5].joints.at("neck") - Eigen::Vector3d(0.5, 0, 1.5)).norm() < 1e-6);
  CHECK(r.GroundTruth2d(1)[4].joints.at("neck").x() == Approx(84));
  CHECK(r.Detections(0)[2].joints.size() == 1);
  CHECK(r.Detections(0)[3].joints.empty());  // no detection line for that frame
  CHECK_THROWS_WITH(r.ReadFrame(0, 8), Catch::Contains("frame 8 out of range"));
}

std::string OpenError(const std::filesystem::path& dir) {
  try {
    SessionReader r(dir);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "no error";
}

void Replace(const std::filesystem::path& path, const std::string& from, const std::string& to) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  std::string s = ss.str();
  REQUIRE(s.find(from) != std::string::npos);
  s.replace(s.find(from), from.size(), to);
  std::ofstream(path, std::ios::trunc) << s;
}

TEST_CASE("broken sessions are rejected naming the file and frame") {
  SECTION("missing video") {
    const Written w = WriteSession("session_missing_video");
    std::filesystem::remove(w.dir / "cameras/cam_02.mkv");
    CHECK_THAT(OpenError(w.dir), Catch::Contains("cam_02.mkv") && Catch::Contains("missing"));
  }
  SECTION("index out of order") {
    const Written w = WriteSession("session_index_order");
    Replace(w.dir / "cameras/cam_01.csv", "\n3,", "\n4,");
    CHECK_THAT(OpenError(w.dir),
               Catch::Contains("cam_01.csv:5") && Catch::Contains("frame 4 out of order"));
  }
  SECTION("timestamps going back") {
    const Written w = WriteSession("session_index_time");
    Replace(w.dir / "cameras/cam_01.csv", "\n3,100000000,", "\n3,1,");
    CHECK_THAT(OpenError(w.dir), Catch::Contains("cam_01.csv") && Catch::Contains("frame 3"));
  }
  SECTION("frame count mismatch / truncated video") {
    const Written w = WriteSession("session_truncated");
    Replace(w.dir / "session.yaml", "num_frames: 8", "num_frames: 12");
    CHECK_THAT(OpenError(w.dir),
               Catch::Contains("cam_01.csv") && Catch::Contains("frame 8 missing"));
    // Index claims 12 frames too: the video is then the short one.
    std::ofstream idx(w.dir / "cameras/cam_01.csv", std::ios::app);
    for (int f = 8; f < 12; ++f) idx << f << "," << FrameTimestampNs(f, 30) << ",ok\n";
    idx.close();
    std::ofstream idx2(w.dir / "cameras/cam_02.csv", std::ios::app);
    for (int f = 8; f < 12; ++f) idx2 << f << "," << FrameTimestampNs(f, 30) + 2000 << ",ok\n";
    idx2.close();
    const std::string e = OpenError(w.dir);
    CHECK_THAT(e, Catch::Contains("cam_01.mkv") && Catch::Contains("truncated at frame 8"));
  }
  SECTION("not a session") {
    CHECK_THAT(OpenError(testing::MakeTempDir("session_empty")),
               Catch::Contains("session.yaml") && Catch::Contains("missing"));
  }
}

TEST_CASE("pose files: format, order and malformed lines") {
  const PoseFrame p{
      12, 400000000, {{"neck", Eigen::Vector3d(1, 2, 3)}, {"l_wrist", Eigen::Vector3d(NAN, 0, 0)}}};
  const std::string line = FormatPoseLine(p);
  CHECK(line ==
        "{\"frame\": 12, \"timestamp_ns\": 400000000, \"joints\": {\"neck\": [1.000000, 2.000000, "
        "3.000000]}}");
  const PoseFrame q = ParsePoseLine(line, "x", 1);
  CHECK(q.frame == 12);
  CHECK(q.joints.size() == 1);
  CHECK_THROWS_WITH(ParsePoseLine("{\"frame\": 1}", "poses.jsonl", 7),
                    Catch::Contains("poses.jsonl:7") && Catch::Contains("timestamp_ns"));
  CHECK_THROWS_WITH(
      ParsePoseLine("{\"frame\": 1, \"timestamp_ns\": 0, \"joints\": {\"neck\": [1, 2]}}", "p", 2),
      Catch::Contains("neck"));
  const auto dir = testing::MakeTempDir("pose_order");
  std::ofstream(dir / "p.jsonl") << FormatPoseLine({2, 0, {}}) << "\n"
                                 << FormatPoseLine({1, 0, {}}) << "\n";
  CHECK_THROWS_WITH(ReadPoseFile(dir / "p.jsonl"),
                    Catch::Contains("p.jsonl:2") && Catch::Contains("frame 1 after frame 2"));
}

}  // namespace
}  // namespace stagecap

#include "io/replay.h"

namespace stagecap {
namespace {

TEST_CASE("replay yields synchronized framesets with detections, in order, optionally looping") {
  const Written w = WriteSession("session_replay", 5);
  ReplayReader replay(w.dir, /*loop=*/true);
  for (int k = 0; k < 7; ++k) {
    const auto fs = replay.Next();
    REQUIRE(fs.has_value());
    const int f = k % 5;
    CHECK(fs->frame == f);
    REQUIRE(fs->views.size() == 2);
    CHECK(fs->views[1].timestamp_ns == FrameTimestampNs(f, 30) + 1000);
    CHECK(cv::norm(fs->views[0].image, w.frames[0][f], cv::NORM_INF) == 0);
    REQUIRE(fs->views[0].detections != nullptr);
    CHECK(fs->views[0].detections->joints.size() == (f % 2 == 0 ? 1u : 0u));
  }
  ReplayReader once(w.dir);
  int count = 0;
  while (once.Next()) ++count;
  CHECK(count == 5);
}

TEST_CASE("HuffYUV sessions are lossless too") {
  const auto dir = testing::MakeTempDir("session_huffyuv");
  CameraRingOptions ring;
  ring.num_cameras = 1;
  ring.width = 64;
  ring.height = 48;
  SessionInfo info;
  info.codec = VideoCodec::kHuffyuv;
  info.has_gt = true;
  cv::RNG rng(9);
  std::vector<cv::Mat> frames, labels;
  {
    SessionWriter writer(dir, info, MakeCameraRing(ring));
    for (int f = 0; f < 4; ++f) {
      cv::Mat img(48, 64, CV_8UC3), lab(48, 64, CV_8U);
      rng.fill(img, cv::RNG::UNIFORM, 0, 256);
      rng.fill(lab, cv::RNG::UNIFORM, 0, 6);
      writer.WriteGroundTruth3d({f, FrameTimestampNs(f, 30), {}});
      writer.WriteFrame(0, f, FrameTimestampNs(f, 30), img);
      writer.WriteLabels(0, lab);
      writer.WriteGroundTruth2d(0, {f, FrameTimestampNs(f, 30), {}});
      frames.push_back(img);
      labels.push_back(lab);
    }
  }
  SessionReader r(dir);
  CHECK(r.info().codec == VideoCodec::kHuffyuv);
  for (int f = 3; f >= 0; --f) {
    CHECK(cv::norm(r.ReadFrame(0, f), frames[f], cv::NORM_INF) == 0);
    CHECK(cv::norm(r.ReadLabels(0, f), labels[f], cv::NORM_INF) == 0);
  }
}

}  // namespace
}  // namespace stagecap
