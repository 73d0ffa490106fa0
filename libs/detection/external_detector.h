#pragma once
// External 2D detections over ZeroMQ: a studio runs any detector (another
// model, a GPU box) and feeds stagecap. stagecap binds a PULL socket at
// `endpoint`; detector processes connect with PUSH and send one message per
// view and frame, a JSON object in the session's joint-file layout plus the
// camera (index in calibration order, or name):
//
//   {"camera": 0, "frame": 12, "timestamp_ns": 400000000,
//    "joints": {"neck": [u, v, confidence], ...}}
//
// Pixels of the view's image (joint_detector.h); unknown joint names are
// ignored. Detect() returns the message for the request's camera and frame,
// waiting at most `timeout_ms` for it; messages for other views or later
// frames are kept for their own request; messages for a frame at or before
// the last request of their camera are dropped (they come too late). A malformed message is logged
// (warning naming the sender's field) and skipped, never fatal.
// One thread at a time (the socket is not thread-safe).

#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "detection/joint_detector.h"

namespace stagecap {

struct ExternalDetectorOptions {
  std::string endpoint = "tcp://*:5557";  // ZeroMQ endpoint to bind, non-empty
  int timeout_ms = 50;                    // wait per request, >= 0
  int max_pending = 1024;                 // buffered messages kept, >= 1
  std::vector<std::string> camera_names;  // to resolve "camera": "<name>"
  bool Check() const;
};

class ExternalDetector : public JointDetector {
 public:
  // Binds the socket; throws DetectorError naming the endpoint when it cannot.
  explicit ExternalDetector(const ExternalDetectorOptions& options);
  ~ExternalDetector() override;

  JointDetection Detect(const DetectionRequest& request) override;
  std::string Name() const override { return "external"; }
  // The endpoint actually bound (resolves a wildcard port, "tcp://127.0.0.1:*").
  std::string bound_endpoint() const;
  int malformed_messages() const { return malformed_; }

 private:
  struct Socket;
  void Accept(const std::string& payload);

  ExternalDetectorOptions options_;
  std::unique_ptr<Socket> socket_;
  std::map<std::pair<int, std::int64_t>, JointDetection> pending_;
  std::map<int, std::int64_t> last_served_;  // camera -> last requested frame
  int malformed_ = 0;
};

// Parses one message (for tests and senders); throws std::invalid_argument
// naming the field. Returns the camera index and the pose.
std::pair<int, PoseFrame> ParseExternalDetection(const std::string& payload,
                                                 const std::vector<std::string>& camera_names);

}  // namespace stagecap
