#pragma once
// 2D joint detectors: one view at a time, image (+ optional person ROI) ->
// the 19 canonical joints (core/joints.h) with a confidence each.
//
// Frames and units: every position is in pixels of the view's image as given
// (distorted image coordinates; x right, y down; the centre of the top-left
// pixel is (0, 0), as in OpenPose files and gt/joints2d). Confidences are in
// [0, 1]; 0 means "not detected" and such a joint carries no position.
//
// A detector instance is used from one thread at a time (it owns its network
// buffers); run one instance per view to detect views in parallel. Backends:
// BlazePose (blazepose.h), recorded detections (file_detector.h).

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/joints.h"
#include "io/pose_jsonl.h"

namespace stagecap {

// Thrown at construction when a detector cannot start: a model file that is
// missing, corrupt or has the wrong input/output shapes; recorded detections
// that cannot be read. what() names the file.
class DetectorError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// An upright square around the person, in image pixels: the square of side
// `side_px` centred at `center_px`, rotated by `rotation_rad` (positive turns
// the square's x axis from image +x towards image +y). rotation 0 = the person
// stands upright in the image.
struct PersonRoi {
  Eigen::Vector2d center_px = Eigen::Vector2d::Zero();
  double side_px = 0;
  double rotation_rad = 0;
};

struct Joint2d {
  Eigen::Vector2d uv_px = Eigen::Vector2d::Zero();
  double confidence = 0;  // [0, 1], 0 = not detected
};

struct JointDetection {
  bool person_found = false;
  std::array<Joint2d, kNumCanonicalJoints> joints{};  // indexed by CanonicalJoint
  // The ROI to use for the next frame of this view (tracking), when the
  // backend can derive one from its result.
  std::optional<PersonRoi> next_roi;
  bool used_person_detector = false;  // the person detector ran for this result
};

struct DetectionRequest {
  int camera = 0;                // view index in the session's calibration order
  std::int64_t frame = 0;        // 0-based frame number
  cv::Mat image;                 // CV_8UC3 BGR; may be empty for recorded backends
  std::optional<PersonRoi> roi;  // e.g. the tracker's predicted projection
};

class JointDetector {
 public:
  virtual ~JointDetector() = default;
  // Throws DetectorError on a bad request (wrong image type, unknown camera).
  virtual JointDetection Detect(const DetectionRequest& request) = 0;
  virtual std::string Name() const = 0;
};

// Session layout of 2D joints: {"frame", "timestamp_ns", "joints": {name:
// [u, v, confidence]}}; joints with confidence 0 are omitted.
PoseFrame ToPoseFrame(const JointDetection& detection, std::int64_t frame,
                      TimestampNs timestamp_ns);
JointDetection FromPoseFrame(const PoseFrame& pose);

// Follows one view with a detector: feeds each result's next_roi into the
// next request, and drops it when the person is lost, so the backend falls
// back to its person detector. An explicit request ROI takes precedence.
class ViewTracker {
 public:
  explicit ViewTracker(JointDetector& detector) : detector_(detector) {}
  JointDetection Detect(DetectionRequest request);
  void Reset() { roi_.reset(); }
  const std::optional<PersonRoi>& roi() const { return roi_; }

 private:
  JointDetector& detector_;
  std::optional<PersonRoi> roi_;
};

}  // namespace stagecap
