#pragma once
// BlazePose (MediaPipe Pose) in-process, on OpenCV DNN: the person detector
// finds the actor when there is no ROI, the landmark model runs on an upright
// square crop around the person, and the 33 BlazePose points are mapped back
// to image pixels and to the 19 canonical joints.
//
// Models: ONNX files made by tools/models/fetch_models.sh from the npm
// package @mediapipe/pose (in the build tree: build/models/mediapipe_pose/).
// Another model can be used when it keeps the same contract:
//   landmark: input [1, 3, S, S] RGB in [0, 1] (S = landmark_input_px);
//     output "Identity" [1, 5 K] = K x (x, y, z, visibility logit, presence
//     logit), x and y in crop pixels (0..S), K >= 35 (0-32: BlazePose points,
//     33-34: the ROI alignment points: hip centre and full-body scale point);
//     output "Identity_1" [1, 1]: person presence in [0, 1].
//   detector: input [1, 3, D, D] RGB in [-1, 1] (D = detector_input_px,
//     letterboxed), output "Identity" [1, A, 12] = box (cx, cy, w, h) and 4
//     keypoints (x, y), in input pixels relative to SSD anchors (strides 8, 16,
//     32, 32, 32; 2 / 2 / 6 anchors per cell); output "Identity_1" [1, A, 1]
//     score logits. Keypoint 0 = hip centre, keypoint 1 = scale point.
// Everything is checked when the detector is constructed (a dry run at the
// configured input sizes); a bad model throws DetectorError naming the file.
//
// Image coordinates as in joint_detector.h (pixel centres at integers).

#include <array>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "detection/joint_detector.h"

namespace stagecap {

struct BlazePoseOptions {
  std::filesystem::path landmark_model_path;  // required
  std::filesystem::path detector_model_path;  // required
  int landmark_input_px = 256;                // model input side, > 0
  int detector_input_px = 224;                // model input side, > 0
  double min_detection_score = 0.5;           // person detector score, (0, 1)
  double nms_iou = 0.3;                       // weighted NMS overlap, (0, 1]
  double min_presence = 0.5;                  // landmark presence to accept, [0, 1]
  double roi_scale = 1.25;                    // ROI side = 2 |kp1 - kp0| * roi_scale, > 0
  int num_threads = 0;  // > 0: cv::setNumThreads (process-wide!); 0 = leave as is
  // The landmark net on XNNPACK (xnnpack_net.h; one thread per detector, a
  // pool of num_threads when > 1) instead of OpenCV's DNN module: the same
  // outputs within float rounding, several times faster here (docs/service.md).
  // A model XNNPACK cannot run (another op set) falls back to OpenCV DNN.
  // The person detector always runs on OpenCV DNN (it runs when a track is lost).
  bool xnnpack_landmarks = true;
  bool Check() const;
};

// The three landmark variants of @mediapipe/pose.
enum class BlazePoseModel { kLite, kFull, kHeavy };
BlazePoseModel ParseBlazePoseModel(const std::string& name);  // lite|full|heavy, throws
                                                              // std::invalid_argument
// The converted models' folder: $STAGECAP_MODEL_DIR when set, else an
// installed stagecap's <prefix>/share/stagecap/models/mediapipe_pose
// (core/install_layout.h) when it exists, else the build tree's
// models/mediapipe_pose.
std::filesystem::path DefaultBlazePoseModelDir();
// Options with both model paths set for `model` in `dir`.
BlazePoseOptions BlazePoseOptionsFor(BlazePoseModel model,
                                     const std::filesystem::path& dir = DefaultBlazePoseModelDir());

class BlazePoseDetector : public JointDetector {
 public:
  // Loads and dry-runs both models. Throws OptionsError (bad options) or
  // DetectorError (missing/corrupt model, wrong input or output shapes).
  explicit BlazePoseDetector(const BlazePoseOptions& options);
  ~BlazePoseDetector() override;

  // request.image: CV_8UC3 BGR, non-empty. With request.roi the landmark model
  // runs on that crop; without one, or when the person is not present in it,
  // the person detector runs first (JointDetection::used_person_detector).
  JointDetection Detect(const DetectionRequest& request) override;
  std::string Name() const override { return "blazepose"; }

  // The 33 BlazePose points of the last successful Detect, image pixels,
  // confidence = sigmoid(visibility). For overlays and diagnostics.
  const std::array<Joint2d, 33>& last_landmarks() const { return last_landmarks_; }
  // The ROI the last landmark run used.
  const std::optional<PersonRoi>& last_roi() const { return last_roi_; }

 private:
  struct Nets;
  std::optional<PersonRoi> DetectPerson(const cv::Mat& image);
  // Landmark model on `roi`; person_found = presence >= min_presence.
  JointDetection Landmarks(const cv::Mat& image, const PersonRoi& roi);

  BlazePoseOptions options_;
  std::unique_ptr<Nets> nets_;
  std::array<Joint2d, 33> last_landmarks_{};
  std::optional<PersonRoi> last_roi_;
};

// The pieces of the pipeline, exposed for tests.
namespace blazepose {

// SSD anchor centres of the pose detector, normalised to [0, 1] of the input
// (strides 8, 16, 32, 32, 32; layers of equal stride share a grid; 2 anchors
// per layer and cell; fixed anchor size 1). 2254 for a 224 input.
std::vector<Eigen::Vector2d> GenerateAnchors(int input_px);

// A decoded person box, normalised to [0, 1] of the detector input.
struct PersonBox {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  Eigen::Vector2d size = Eigen::Vector2d::Zero();
  std::array<Eigen::Vector2d, 4> keypoints;  // zeroed by the constructor
  double score = 0;                          // sigmoid of the logit
  PersonBox() {
    for (auto& k : keypoints) k.setZero();
  }
};
// raw: [A, 12], logits: [A]. Keeps boxes with score >= min_score.
std::vector<PersonBox> DecodeBoxes(const float* raw, const float* logits,
                                   const std::vector<Eigen::Vector2d>& anchors, int input_px,
                                   double min_score);
double IntersectionOverUnion(const PersonBox& a, const PersonBox& b);
// MediaPipe's weighted NMS: clusters around the best remaining box (IoU >
// iou_threshold) are replaced by their score-weighted mean; best first.
std::vector<PersonBox> WeightedNms(std::vector<PersonBox> boxes, double iou_threshold);

// The ROI of MediaPipe's AlignmentPointsRects + RectTransformation: centre at
// `center_px`, side 2 |scale_px - center_px| * roi_scale, rotated so that
// scale_px lies straight above center_px in the crop.
PersonRoi RoiFromAlignmentPoints(const Eigen::Vector2d& center_px, const Eigen::Vector2d& scale_px,
                                 double roi_scale);

// The ROI for a skeleton projected into the view (e.g. the tracker's
// prediction, canonical joints in image pixels): centre at the pelvis,
// rotated so the neck is straight up, side = 2 x the largest pelvis-to-joint
// distance x roi_scale. nullopt without a confident pelvis and neck.
std::optional<PersonRoi> RoiFromJoints(const std::array<Joint2d, kNumCanonicalJoints>& joints,
                                       double roi_scale = 1.25);
// The same for 3D canonical joints (world, metres, e.g. the last tracked
// pose) projected by `camera`; joints behind it are left out.
std::optional<PersonRoi> RoiFromWorldJoints(
    const Camera& camera, const std::array<Eigen::Vector3d, kNumCanonicalJoints>& joints_world,
    double roi_scale = 1.25);

// Affine map (2x3) from crop pixel coordinates (pixel centres at integers,
// crop of side crop_px) to image pixel coordinates, for `roi`.
cv::Matx23d CropToImage(const PersonRoi& roi, int crop_px);
// Affine map from detector-input pixels to image pixels for the letterbox
// (image scaled to fit input_px x input_px, centred, padded).
cv::Matx23d LetterboxToImage(const cv::Size& image_size, int input_px);

// Canonical joints from the 33 BlazePose points (image pixels): pelvis =
// mid-hip, neck = mid-shoulder, spine / chest at 1/3 / 2/3 from pelvis to
// neck, head = mid-ear, toe = foot index; confidence of a derived joint = the
// smallest of its sources.
std::array<Joint2d, kNumCanonicalJoints> CanonicalFromBlazePose(
    const std::array<Joint2d, 33>& points);

// BlazePose point names (MediaPipe's spelling: nose, left_eye_inner, ...).
extern const std::array<const char*, 33> kPointNames;

}  // namespace blazepose
}  // namespace stagecap
