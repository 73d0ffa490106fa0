#pragma once
// Sessions: a recording (live or simulated) in a directory (docs/session_format.md).
//
//   session.yaml            stagecap_session: 1, name, fps, num_frames, cameras, actor, provenance
//   calibration.toml        the cameras (core/calibration_io.h)
//   cameras/<cam>.mkv       lossless video (FFV1 or HuffYUV in Matroska; MJPG .avi, lossy)
//   cameras/<cam>.csv       per-frame index: frame,timestamp_ns,status
//   detections/<cam>.jsonl  optional: 2D joints [u, v, confidence] per frame
//   gt/joints3d.jsonl       optional: ground truth 3D joints (SPEC pose file)
//   gt/joints2d/<cam>.jsonl optional: projected ground truth [u, v, visible]
//   gt/labels/<cam>.mkv     optional: material label video (lossless; label in every channel)
//
// Frame numbers are 0-based and the same for all cameras; timestamp_ns is per
// camera (cameras need not be exactly simultaneous). Readers validate on open
// and throw SessionError naming the file and, where it applies, the frame.

#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/time.h"
#include "io/pose_jsonl.h"

namespace stagecap {

class SessionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class FrameStatus { kOk, kMissing, kIncomplete, kDropped };
const char* FrameStatusName(FrameStatus s);
FrameStatus ParseFrameStatus(const std::string& s);  // throws std::invalid_argument

struct FrameIndexEntry {
  std::int64_t frame = 0;
  TimestampNs timestamp_ns = 0;
  FrameStatus status = FrameStatus::kOk;
};

// kFfv1: lossless, smallest, slowest (~27 ms per 640x480 frame here);
// kHuffyuv: lossless, ~1.6x larger, ~8x faster; kMjpg: lossy.
enum class VideoCodec { kFfv1, kHuffyuv, kMjpg };
const char* VideoCodecName(VideoCodec c);
VideoCodec ParseVideoCodec(const std::string& name);  // throws std::invalid_argument

struct SessionInfo {
  std::string name = "session";
  double fps = 30;
  std::int64_t num_frames = 0;
  VideoCodec codec = VideoCodec::kFfv1;
  std::string actor;                              // actor file or description
  std::map<std::string, std::string> provenance;  // generator, scenario, seed, created, ...
  bool has_detections = false;
  bool has_gt = false;
};

// Writes a session. Frames must be written in increasing frame order per
// camera. The per-camera calls (WriteFrame, WriteLabels, WriteDetections,
// WriteGroundTruth2d) may run concurrently for different cameras; the others
// from one thread. session.yaml is written at Open (num_frames 0) and rewritten by
// Close, so an interrupted session still opens (up to the index on disk).
class SessionWriter {
 public:
  SessionWriter(const std::filesystem::path& dir, const SessionInfo& info,
                const std::vector<Camera>& cameras);
  ~SessionWriter();
  SessionWriter(const SessionWriter&) = delete;
  SessionWriter& operator=(const SessionWriter&) = delete;

  // image: CV_8UC3 BGR of the camera's size.
  void WriteFrame(int camera, std::int64_t frame, TimestampNs timestamp_ns, const cv::Mat& image,
                  FrameStatus status = FrameStatus::kOk);
  void WriteLabels(int camera, const cv::Mat& labels);  // CV_8U, the frame just written
  void WriteDetections(int camera, const PoseFrame& joints2d);
  void WriteGroundTruth3d(const PoseFrame& joints3d);
  void WriteGroundTruth2d(int camera, const PoseFrame& joints2d);
  // Rewrites session.yaml with num_frames (frames every camera already has on
  // disk), so that a crash after it leaves a session that opens with that many
  // frames. From the controlling thread; per-camera writes may go on meanwhile.
  void Checkpoint(std::int64_t num_frames);
  void Close();  // idempotent

  const std::filesystem::path& dir() const { return dir_; }

 private:
  struct CameraStreams;
  void WriteYaml(std::int64_t num_frames);

  std::filesystem::path dir_;
  SessionInfo info_;
  std::vector<Camera> cameras_;
  std::vector<std::unique_ptr<CameraStreams>> streams_;
  std::unique_ptr<PoseFileWriter> gt3d_;
  bool closed_ = false;
};

// Reads and validates a session; random access by frame.
class SessionReader {
 public:
  // Validates: session.yaml fields, calibration, per camera the video (opens,
  // frame count) and index (complete, frames in order, timestamps not
  // decreasing); optional files when present.
  explicit SessionReader(const std::filesystem::path& dir);
  ~SessionReader();

  const SessionInfo& info() const { return info_; }
  const std::vector<Camera>& cameras() const { return cameras_; }
  std::int64_t num_frames() const { return info_.num_frames; }
  const std::vector<FrameIndexEntry>& index(int camera) const;

  // CV_8UC3 BGR. Sequential reads are fast; any other order seeks. Throws
  // SessionError (file, frame) when the video is truncated.
  cv::Mat ReadFrame(int camera, std::int64_t frame);
  bool has_labels() const;
  cv::Mat ReadLabels(int camera, std::int64_t frame);  // CV_8U

  // Empty joints when the file has no line for the frame.
  const std::vector<PoseFrame>& GroundTruth3d() const { return gt3d_; }
  const std::vector<PoseFrame>& GroundTruth2d(int camera) const;
  const std::vector<PoseFrame>& Detections(int camera) const;

 private:
  struct VideoStream;
  cv::Mat Read(VideoStream& stream, std::int64_t frame, const std::string& what);

  std::filesystem::path dir_;
  SessionInfo info_;
  std::vector<Camera> cameras_;
  std::vector<std::vector<FrameIndexEntry>> index_;
  std::vector<std::unique_ptr<VideoStream>> video_, labels_;
  std::vector<PoseFrame> gt3d_;
  std::vector<std::vector<PoseFrame>> gt2d_, detections_;
};

}  // namespace stagecap
