#include "io/session.h"

#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <yaml-cpp/yaml.h>

#include "core/calibration_io.h"
#include "core/check.h"
#include "core/logging.h"

namespace stagecap {

const char* FrameStatusName(FrameStatus s) {
  switch (s) {
    case FrameStatus::kOk:
      return "ok";
    case FrameStatus::kMissing:
      return "missing";
    case FrameStatus::kIncomplete:
      return "incomplete";
    case FrameStatus::kDropped:
      return "dropped";
  }
  return "?";
}

FrameStatus ParseFrameStatus(const std::string& s) {
  for (FrameStatus f :
       {FrameStatus::kOk, FrameStatus::kMissing, FrameStatus::kIncomplete, FrameStatus::kDropped}) {
    if (s == FrameStatusName(f)) return f;
  }
  throw std::invalid_argument(
      fmt::format("unknown frame status '{}' (ok, missing, incomplete, dropped)", s));
}

const char* VideoCodecName(VideoCodec c) {
  switch (c) {
    case VideoCodec::kFfv1:
      return "ffv1";
    case VideoCodec::kHuffyuv:
      return "huffyuv";
    case VideoCodec::kMjpg:
      return "mjpg";
  }
  return "?";
}

VideoCodec ParseVideoCodec(const std::string& name) {
  for (VideoCodec c : {VideoCodec::kFfv1, VideoCodec::kHuffyuv, VideoCodec::kMjpg}) {
    if (name == VideoCodecName(c)) return c;
  }
  throw std::invalid_argument(fmt::format("unknown codec '{}' (ffv1, huffyuv, mjpg)", name));
}

namespace {

std::string VideoName(const Camera& c, VideoCodec codec) {
  return "cameras/" + c.name + (codec == VideoCodec::kMjpg ? ".avi" : ".mkv");
}
std::string IndexName(const Camera& c) { return "cameras/" + c.name + ".csv"; }

cv::VideoWriter OpenWriter(const std::filesystem::path& path, VideoCodec codec, double fps,
                           cv::Size size, bool color) {
  const int fourcc = codec == VideoCodec::kFfv1      ? cv::VideoWriter::fourcc('F', 'F', 'V', '1')
                     : codec == VideoCodec::kHuffyuv ? cv::VideoWriter::fourcc('H', 'F', 'Y', 'U')
                                                     : cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
  cv::VideoWriter w(path.string(), cv::CAP_FFMPEG, fourcc, fps, size, color);
  if (!w.isOpened()) {
    throw SessionError(
        fmt::format("{}: cannot open video writer ({} through OpenCV's FFmpeg backend)",
                    path.string(), VideoCodecName(codec)));
  }
  return w;
}

}  // namespace

struct SessionWriter::CameraStreams {
  cv::VideoWriter video, labels;
  std::ofstream index;
  std::unique_ptr<PoseFileWriter> detections, gt2d;
  std::int64_t last_frame = -1;
  bool labels_gray = true;
  cv::Mat labels_bgr;  // reused buffer
};

SessionWriter::SessionWriter(const std::filesystem::path& dir, const SessionInfo& info,
                             const std::vector<Camera>& cameras)
    : dir_(dir), info_(info), cameras_(cameras) {
  std::error_code ec;
  for (const char* sub : {"cameras", "detections", "gt", "gt/joints2d", "gt/labels"}) {
    if ((std::string(sub).rfind("gt", 0) == 0 && !info.has_gt) ||
        (std::string(sub) == "detections" && !info.has_detections)) {
      continue;
    }
    std::filesystem::create_directories(dir / sub, ec);
    if (ec)
      throw SessionError(fmt::format("{}: cannot create: {}", (dir / sub).string(), ec.message()));
  }
  WriteCalibrationToml(cameras, dir / "calibration.toml");
  for (const Camera& c : cameras) {
    auto s = std::make_unique<CameraStreams>();
    const cv::Size size(c.width, c.height);
    s->video = OpenWriter(dir / VideoName(c, info.codec), info.codec, info.fps, size, true);
    s->index.open(dir / IndexName(c), std::ios::trunc);
    if (!s->index)
      throw SessionError(fmt::format("{}: cannot write", (dir / IndexName(c)).string()));
    s->index << "frame,timestamp_ns,status\n";
    if (info.has_gt) {
      // Labels are always lossless: FFV1 gray in FFV1 sessions, else HuffYUV
      // (the label in all three channels; readers take the first).
      s->labels_gray = info.codec == VideoCodec::kFfv1;
      s->labels =
          OpenWriter(dir / ("gt/labels/" + c.name + ".mkv"),
                     s->labels_gray ? VideoCodec::kFfv1 : VideoCodec::kHuffyuv, info.fps, size,
                     /*color=*/!s->labels_gray);
      s->gt2d = std::make_unique<PoseFileWriter>(dir / ("gt/joints2d/" + c.name + ".jsonl"));
    }
    if (info.has_detections)
      s->detections = std::make_unique<PoseFileWriter>(dir / ("detections/" + c.name + ".jsonl"));
    streams_.push_back(std::move(s));
  }
  if (info.has_gt) gt3d_ = std::make_unique<PoseFileWriter>(dir / "gt/joints3d.jsonl");
  WriteYaml(0);
}

SessionWriter::~SessionWriter() {
  try {
    Close();
  } catch (const std::exception& e) {
    GetLogger("io")->error("{}: closing the session failed: {}", dir_.string(), e.what());
  }
}

void SessionWriter::WriteYaml(std::int64_t num_frames) {
  YAML::Emitter y;
  y << YAML::BeginMap << YAML::Key << "stagecap_session" << YAML::Value << 1;
  y << YAML::Key << "name" << YAML::Value << info_.name;
  y << YAML::Key << "fps" << YAML::Value << info_.fps;
  y << YAML::Key << "num_frames" << YAML::Value << num_frames;
  y << YAML::Key << "codec" << YAML::Value << VideoCodecName(info_.codec);
  y << YAML::Key << "calibration" << YAML::Value << "calibration.toml";
  y << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const Camera& c : cameras_) {
    y << YAML::BeginMap << YAML::Key << "name" << YAML::Value << c.name << YAML::Key << "video"
      << YAML::Value << VideoName(c, info_.codec) << YAML::Key << "index" << YAML::Value
      << IndexName(c) << YAML::Key << "size" << YAML::Value << YAML::Flow
      << std::vector<int>{c.width, c.height} << YAML::EndMap;
  }
  y << YAML::EndSeq;
  y << YAML::Key << "actor" << YAML::Value << info_.actor;
  y << YAML::Key << "detections" << YAML::Value << info_.has_detections;
  y << YAML::Key << "ground_truth" << YAML::Value << info_.has_gt;
  y << YAML::Key << "provenance" << YAML::Value << YAML::BeginMap;
  for (const auto& [k, v] : info_.provenance) y << YAML::Key << k << YAML::Value << v;
  y << YAML::EndMap << YAML::EndMap;
  const std::filesystem::path tmp = dir_ / "session.yaml.tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << "# stagecap session (docs/session_format.md)\n" << y.c_str() << "\n";
    if (!out) throw SessionError(fmt::format("{}: write failed", tmp.string()));
  }
  std::filesystem::rename(tmp, dir_ / "session.yaml");
}

void SessionWriter::WriteFrame(int camera, std::int64_t frame, TimestampNs timestamp_ns,
                               const cv::Mat& image, FrameStatus status) {
  STAGECAP_CHECK(camera >= 0 && camera < static_cast<int>(streams_.size()));
  CameraStreams& s = *streams_[camera];
  STAGECAP_CHECK_MSG(frame == s.last_frame + 1, "frames must be written in order ({} after {})",
                     frame, s.last_frame);
  STAGECAP_CHECK(image.type() == CV_8UC3 && image.cols == cameras_[camera].width &&
                 image.rows == cameras_[camera].height);
  s.video.write(image);
  s.index << frame << ',' << timestamp_ns << ',' << FrameStatusName(status) << '\n';
  s.index.flush();
  if (!s.index)
    throw SessionError(fmt::format("{}: write failed at frame {}",
                                   (dir_ / IndexName(cameras_[camera])).string(), frame));
  s.last_frame = frame;
}

void SessionWriter::WriteLabels(int camera, const cv::Mat& labels) {
  CameraStreams& s = *streams_[camera];
  STAGECAP_CHECK(s.labels.isOpened() && labels.type() == CV_8U);
  if (s.labels_gray) {
    s.labels.write(labels);
  } else {
    cv::cvtColor(labels, s.labels_bgr, cv::COLOR_GRAY2BGR);
    s.labels.write(s.labels_bgr);
  }
}

void SessionWriter::WriteDetections(int camera, const PoseFrame& joints2d) {
  STAGECAP_CHECK(streams_[camera]->detections != nullptr);
  streams_[camera]->detections->Write(joints2d);
}

void SessionWriter::WriteGroundTruth3d(const PoseFrame& joints3d) {
  STAGECAP_CHECK(gt3d_ != nullptr);
  gt3d_->Write(joints3d);
}

void SessionWriter::WriteGroundTruth2d(int camera, const PoseFrame& joints2d) {
  STAGECAP_CHECK(streams_[camera]->gt2d != nullptr);
  streams_[camera]->gt2d->Write(joints2d);
}

void SessionWriter::Checkpoint(std::int64_t num_frames) {
  if (!closed_) WriteYaml(num_frames);
}

void SessionWriter::Close() {
  if (closed_) return;
  closed_ = true;
  for (auto& s : streams_) {
    s->video.release();
    s->labels.release();
    s->index.close();
  }
  std::int64_t frames = 0;
  for (const auto& s : streams_) frames = std::max(frames, s->last_frame + 1);
  WriteYaml(frames);
}

// ---------------------------------------------------------------------------

struct SessionReader::VideoStream {
  std::filesystem::path path;
  cv::VideoCapture capture;
  std::int64_t next = 0;
};

namespace {

std::vector<FrameIndexEntry> ReadIndex(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw SessionError(fmt::format("{}: missing frame index", path.string()));
  std::string line;
  if (!std::getline(in, line) || line.rfind("frame,timestamp_ns,status", 0) != 0) {
    throw SessionError(
        fmt::format("{}:1: expected the header 'frame,timestamp_ns,status'", path.string()));
  }
  std::vector<FrameIndexEntry> out;
  int n = 1;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string f, t, st;
    if (!std::getline(ss, f, ',') || !std::getline(ss, t, ',') || !std::getline(ss, st)) {
      throw SessionError(
          fmt::format("{}:{}: expected frame,timestamp_ns,status", path.string(), n));
    }
    FrameIndexEntry e;
    try {
      e.frame = std::stoll(f);
      e.timestamp_ns = std::stoll(t);
      e.status = ParseFrameStatus(st);
    } catch (const std::exception& ex) {
      throw SessionError(fmt::format("{}:{}: {}", path.string(), n, ex.what()));
    }
    if (e.frame != static_cast<std::int64_t>(out.size())) {
      throw SessionError(fmt::format("{}:{}: frame {} out of order (expected frame {})",
                                     path.string(), n, e.frame, out.size()));
    }
    if (!out.empty() && e.timestamp_ns < out.back().timestamp_ns) {
      throw SessionError(
          fmt::format("{}:{}: frame {}: timestamp {} ns goes back in time (previous {} ns)",
                      path.string(), n, e.frame, e.timestamp_ns, out.back().timestamp_ns));
    }
    out.push_back(e);
  }
  return out;
}

std::vector<PoseFrame> ReadPerFrame(const std::filesystem::path& path, std::int64_t num_frames) {
  std::vector<PoseFrame> out(num_frames);
  for (std::int64_t f = 0; f < num_frames; ++f) out[f].frame = f;
  for (PoseFrame& p : ReadPoseFile(path)) {
    if (p.frame < 0 || p.frame >= num_frames) {
      throw SessionError(fmt::format("{}: frame {} is outside the session (0..{})", path.string(),
                                     p.frame, num_frames - 1));
    }
    out[p.frame] = std::move(p);
  }
  return out;
}

}  // namespace

SessionReader::SessionReader(const std::filesystem::path& dir) : dir_(dir) {
  const std::filesystem::path yaml_path = dir / "session.yaml";
  if (!std::filesystem::exists(yaml_path))
    throw SessionError(fmt::format("{}: missing (not a stagecap session)", yaml_path.string()));
  YAML::Node y;
  try {
    y = YAML::LoadFile(yaml_path.string());
  } catch (const YAML::Exception& e) {
    throw SessionError(fmt::format("{}:{}: {}", yaml_path.string(), e.mark.line + 1, e.msg));
  }
  if (!y.IsMap())
    throw SessionError(fmt::format("{}: expected a map of session fields", yaml_path.string()));
  auto field = [&](const char* key) {
    if (!y[key]) throw SessionError(fmt::format("{}: missing field '{}'", yaml_path.string(), key));
    return y[key];
  };
  try {
    info_.name = field("name").as<std::string>();
    info_.fps = field("fps").as<double>();
    info_.num_frames = field("num_frames").as<std::int64_t>();
    if (y["codec"]) {
      try {
        info_.codec = ParseVideoCodec(y["codec"].as<std::string>());
      } catch (const std::invalid_argument& e) {
        throw SessionError(fmt::format("{}: codec: {}", yaml_path.string(), e.what()));
      }
    }
    if (y["actor"]) info_.actor = y["actor"].as<std::string>();
    info_.has_detections = y["detections"] && y["detections"].as<bool>();
    info_.has_gt = y["ground_truth"] && y["ground_truth"].as<bool>();
    if (y["provenance"]) {
      for (const auto& kv : y["provenance"])
        info_.provenance[kv.first.as<std::string>()] = kv.second.as<std::string>();
    }
  } catch (const YAML::Exception& e) {
    throw SessionError(fmt::format("{}:{}: {}", yaml_path.string(), e.mark.line + 1, e.msg));
  }
  if (!(info_.fps > 0))
    throw SessionError(fmt::format("{}: fps must be positive", yaml_path.string()));
  if (info_.num_frames < 0)
    throw SessionError(fmt::format("{}: num_frames must be >= 0", yaml_path.string()));
  // A string field (file names), or an error naming it.
  auto text = [&](const YAML::Node& node, const std::string& what) {
    try {
      if (!node || !node.IsScalar()) throw YAML::Exception(node.Mark(), "missing or not a string");
      return node.as<std::string>();
    } catch (const YAML::Exception& e) {
      throw SessionError(fmt::format("{}: {}: {}", yaml_path.string(), what, e.msg));
    }
  };
  cameras_ = ReadCalibrationToml(
      dir / (y["calibration"] ? text(y["calibration"], "calibration") : "calibration.toml"));
  const YAML::Node cams = field("cameras");
  if (!cams.IsSequence() || cams.size() != cameras_.size()) {
    throw SessionError(fmt::format("{}: cameras: {} listed, calibration.toml has {}",
                                   yaml_path.string(), cams.IsSequence() ? cams.size() : 0,
                                   cameras_.size()));
  }
  for (size_t c = 0; c < cameras_.size(); ++c) {
    const std::string where = fmt::format("cameras[{}]", c);
    if (!cams[c].IsMap())
      throw SessionError(fmt::format("{}: {}: expected {{name, video, index}}", yaml_path.string(), where));
    const std::string name = text(cams[c]["name"], where + ".name");
    if (name != cameras_[c].name) {
      throw SessionError(fmt::format("{}: cameras[{}] is '{}' but calibration.toml has '{}' there",
                                     yaml_path.string(), c, name, cameras_[c].name));
    }
    const std::filesystem::path index_path = dir / text(cams[c]["index"], where + ".index");
    index_.push_back(ReadIndex(index_path));
    if (static_cast<std::int64_t>(index_.back().size()) < info_.num_frames) {
      throw SessionError(fmt::format(
          "{}: {} frames indexed, session.yaml says {} (frame {} missing)", index_path.string(),
          index_.back().size(), info_.num_frames, index_.back().size()));
    }
    auto v = std::make_unique<VideoStream>();
    v->path = dir / text(cams[c]["video"], where + ".video");
    if (!std::filesystem::exists(v->path))
      throw SessionError(fmt::format("{}: missing video", v->path.string()));
    if (!v->capture.open(v->path.string(), cv::CAP_FFMPEG)) {
      throw SessionError(fmt::format("{}: cannot open video", v->path.string()));
    }
    const double count = v->capture.get(cv::CAP_PROP_FRAME_COUNT);
    if (count > 0 && static_cast<std::int64_t>(count) < info_.num_frames) {
      throw SessionError(fmt::format(
          "{}: video has {} frames, the session {} (truncated at frame {})", v->path.string(),
          static_cast<std::int64_t>(count), info_.num_frames, static_cast<std::int64_t>(count)));
    }
    video_.push_back(std::move(v));
    if (info_.has_gt) {
      auto l = std::make_unique<VideoStream>();
      l->path = dir / ("gt/labels/" + cameras_[c].name + ".mkv");
      if (!std::filesystem::exists(l->path))
        throw SessionError(fmt::format("{}: missing label video", l->path.string()));
      if (!l->capture.open(l->path.string(), cv::CAP_FFMPEG)) {
        throw SessionError(fmt::format("{}: cannot open label video", l->path.string()));
      }
      labels_.push_back(std::move(l));
      gt2d_.push_back(
          ReadPerFrame(dir / ("gt/joints2d/" + cameras_[c].name + ".jsonl"), info_.num_frames));
    }
    if (info_.has_detections) {
      detections_.push_back(
          ReadPerFrame(dir / ("detections/" + cameras_[c].name + ".jsonl"), info_.num_frames));
    }
  }
  if (info_.has_gt) {
    gt3d_ = ReadPerFrame(dir / "gt/joints3d.jsonl", info_.num_frames);
  }
}

SessionReader::~SessionReader() = default;

const std::vector<FrameIndexEntry>& SessionReader::index(int camera) const {
  return index_.at(camera);
}

cv::Mat SessionReader::Read(VideoStream& s, std::int64_t frame, const std::string& what) {
  if (frame < 0 || frame >= info_.num_frames) {
    throw SessionError(fmt::format("{}: frame {} out of range 0..{}", s.path.string(), frame,
                                   info_.num_frames - 1));
  }
  if (frame != s.next) s.capture.set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(frame));
  cv::Mat image;
  if (!s.capture.read(image) || image.empty()) {
    throw SessionError(fmt::format("{}: cannot read {} frame {} (truncated video?)",
                                   s.path.string(), what, frame));
  }
  s.next = frame + 1;
  return image;
}

cv::Mat SessionReader::ReadFrame(int camera, std::int64_t frame) {
  return Read(*video_.at(camera), frame, "frame");
}

bool SessionReader::has_labels() const { return !labels_.empty(); }

cv::Mat SessionReader::ReadLabels(int camera, std::int64_t frame) {
  if (labels_.empty())
    throw SessionError(fmt::format("{}: the session has no label videos", dir_.string()));
  cv::Mat bgr = Read(*labels_.at(camera), frame, "label");
  if (bgr.channels() == 1) return bgr;
  cv::Mat gray;
  cv::extractChannel(bgr, gray, 0);
  return gray;
}

const std::vector<PoseFrame>& SessionReader::GroundTruth2d(int camera) const {
  if (gt2d_.empty())
    throw SessionError(fmt::format("{}: the session has no ground truth", dir_.string()));
  return gt2d_.at(camera);
}

const std::vector<PoseFrame>& SessionReader::Detections(int camera) const {
  if (detections_.empty())
    throw SessionError(fmt::format("{}: the session has no detections", dir_.string()));
  return detections_.at(camera);
}

}  // namespace stagecap
