#include "detection/blazepose.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <opencv2/core/utility.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "core/install_layout.h"
#include "core/logging.h"
#include "core/options.h"
#include "detection/xnnpack_net.h"

#ifndef STAGECAP_DEFAULT_MODEL_DIR
#define STAGECAP_DEFAULT_MODEL_DIR "models/mediapipe_pose"
#endif

namespace stagecap {
namespace {

constexpr int kNumPoints = 33;
constexpr int kValuesPerPoint = 5;
constexpr int kBoxValues = 12;

double Sigmoid(double x) { return 1.0 / (1.0 + std::exp(-x)); }

std::string ShapeText(const cv::Mat& m) {
  std::ostringstream s;
  s << "[";
  for (int i = 0; i < m.dims; ++i) s << (i ? ", " : "") << m.size[i];
  s << "]";
  return s.str();
}

std::string FirstLine(const std::string& text) {
  auto p = text.find('\n');
  return p == std::string::npos ? text : text.substr(0, p);
}

cv::dnn::Net LoadNet(const std::filesystem::path& path, const char* what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw DetectorError(
        fmt::format("{} model '{}': file not found (run the build's detection_models target, or "
                    "set STAGECAP_MODEL_DIR / --model-dir; see README \"2D detections\")",
                    what, path.string()));
  }
  try {
    cv::dnn::Net net = cv::dnn::readNetFromONNX(path.string());
    if (net.empty())
      throw DetectorError(fmt::format("{} model '{}': empty network", what, path.string()));
    net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    return net;
  } catch (const cv::Exception& e) {
    throw DetectorError(fmt::format("{} model '{}': cannot be read as ONNX: {}", what,
                                    path.string(), FirstLine(e.what())));
  }
}

std::vector<cv::Mat> Run(cv::dnn::Net& net, const cv::Mat& blob,
                         const std::vector<std::string>& outputs) {
  net.setInput(blob);
  std::vector<cv::Mat> result;
  net.forward(result, outputs);
  return result;
}

// Affine map of continuous coordinates (pixel centres at .5) to one of pixel
// indices (centres at integers): y + .5 = A (x + .5) + b.
cv::Matx23d ContinuousToIndex(const cv::Matx22d& a, const cv::Vec2d& b) {
  const cv::Vec2d half(0.5, 0.5);
  const cv::Vec2d t = a * half + b - half;
  return cv::Matx23d(a(0, 0), a(0, 1), t[0], a(1, 0), a(1, 1), t[1]);
}

Eigen::Vector2d Apply(const cv::Matx23d& m, double x, double y) {
  return {m(0, 0) * x + m(0, 1) * y + m(0, 2), m(1, 0) * x + m(1, 1) * y + m(1, 2)};
}

double NormalizeRadians(double a) {
  const double two_pi = 2 * std::numbers::pi;
  return a - two_pi * std::floor((a + std::numbers::pi) / two_pi);
}

}  // namespace

bool BlazePoseOptions::Check() const {
  STAGECAP_CHECK_OPTION(!landmark_model_path.empty());
  STAGECAP_CHECK_OPTION(!detector_model_path.empty());
  STAGECAP_CHECK_OPTION_GT(landmark_input_px, 0);
  STAGECAP_CHECK_OPTION_GT(detector_input_px, 0);
  STAGECAP_CHECK_OPTION_GT(min_detection_score, 0.0);
  STAGECAP_CHECK_OPTION_LT(min_detection_score, 1.0);
  STAGECAP_CHECK_OPTION_GT(nms_iou, 0.0);
  STAGECAP_CHECK_OPTION_LE(nms_iou, 1.0);
  STAGECAP_CHECK_OPTION_GE(min_presence, 0.0);
  STAGECAP_CHECK_OPTION_LE(min_presence, 1.0);
  STAGECAP_CHECK_OPTION_GT(roi_scale, 0.0);
  STAGECAP_CHECK_OPTION_GE(num_threads, 0);
  return true;
}

BlazePoseModel ParseBlazePoseModel(const std::string& name) {
  if (name == "lite") return BlazePoseModel::kLite;
  if (name == "full") return BlazePoseModel::kFull;
  if (name == "heavy") return BlazePoseModel::kHeavy;
  throw std::invalid_argument("unknown BlazePose model '" + name + "' (lite|full|heavy)");
}

std::filesystem::path DefaultBlazePoseModelDir() {
  if (const char* env = std::getenv("STAGECAP_MODEL_DIR"); env && *env) return env;
  if (const auto layout = InstalledLayout()) {
    const std::filesystem::path installed = layout->data_dir / "models" / "mediapipe_pose";
    std::error_code ec;
    if (std::filesystem::is_directory(installed, ec)) return installed;
  }
  return STAGECAP_DEFAULT_MODEL_DIR;
}

BlazePoseOptions BlazePoseOptionsFor(BlazePoseModel model, const std::filesystem::path& dir) {
  BlazePoseOptions options;
  const char* name = model == BlazePoseModel::kLite   ? "pose_landmark_lite.onnx"
                     : model == BlazePoseModel::kFull ? "pose_landmark_full.onnx"
                                                      : "pose_landmark_heavy.onnx";
  options.landmark_model_path = dir / name;
  options.detector_model_path = dir / "pose_detection.onnx";
  return options;
}

struct BlazePoseDetector::Nets {
  cv::dnn::Net landmark, detector;
  std::unique_ptr<XnnpackNet> landmark_xnnpack;  // null: the landmark net on OpenCV DNN
  cv::Mat rgb;                                   // the crop in RGB order (XNNPACK's input)
  std::vector<Eigen::Vector2d> anchors;
  int num_landmarks = 0;
};

BlazePoseDetector::BlazePoseDetector(const BlazePoseOptions& options)
    : options_(options), nets_(std::make_unique<Nets>()) {
  ThrowIfInvalid(options_, "BlazePoseOptions");
  if (options_.num_threads > 0) cv::setNumThreads(options_.num_threads);
  nets_->landmark = LoadNet(options_.landmark_model_path, "landmark");
  nets_->detector = LoadNet(options_.detector_model_path, "person detector");
  nets_->anchors = blazepose::GenerateAnchors(options_.detector_input_px);

  // Dry runs at the configured sizes: a model with another input size or
  // other outputs fails here, at start-up, not mid-stream.
  const int s = options_.landmark_input_px;
  const int d = options_.detector_input_px;
  auto dry_run = [](cv::dnn::Net& net, int side, const std::filesystem::path& path,
                    const char* what) {
    const int shape[] = {1, 3, side, side};
    cv::Mat blob(4, shape, CV_32F, cv::Scalar(0.5));
    // OpenCV logs its own multi-line shape dump on failure; the one error
    // below says what matters.
    const auto level = cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    try {
      auto outputs = Run(net, blob, {"Identity", "Identity_1"});
      cv::utils::logging::setLogLevel(level);
      return outputs;
    } catch (const cv::Exception& e) {
      cv::utils::logging::setLogLevel(level);
      throw DetectorError(
          fmt::format("{} model '{}': does not run on input [1, 3, {}, {}] with outputs Identity, "
                      "Identity_1 (wrong input size or not a BlazePose-style model?): {}",
                      what, path.string(), side, side, FirstLine(e.what())));
    }
  };
  auto lm = dry_run(nets_->landmark, s, options_.landmark_model_path, "landmark");
  if (lm[0].total() % kValuesPerPoint != 0 || lm[0].total() < 35 * kValuesPerPoint ||
      lm[1].total() != 1) {
    throw DetectorError(fmt::format(
        "landmark model '{}': outputs Identity {} / Identity_1 {}, expected [1, 5 K] with K >= "
        "35 and [1, 1]",
        options_.landmark_model_path.string(), ShapeText(lm[0]), ShapeText(lm[1])));
  }
  nets_->num_landmarks = static_cast<int>(lm[0].total() / kValuesPerPoint);
  if (options_.xnnpack_landmarks) {
    try {
      auto net = std::make_unique<XnnpackNet>(options_.landmark_model_path,
                                              std::vector<std::string>{"Identity", "Identity_1"},
                                              std::max(1, options_.num_threads));
      if (net->input_height() != s || net->input_width() != s || net->input_channels() != 3)
        throw std::runtime_error(fmt::format("input {}x{}x{}, expected {}x{}x3",
                                             net->input_height(), net->input_width(),
                                             net->input_channels(), s, s));
      nets_->landmark_xnnpack = std::move(net);
    } catch (const std::exception& e) {
      GetLogger("detection")
          ->info("BlazePose: the landmark model runs on OpenCV DNN (XNNPACK cannot: {})", e.what());
    }
  }
  auto det = dry_run(nets_->detector, d, options_.detector_model_path, "person detector");
  const std::size_t a = nets_->anchors.size();
  if (det[0].total() != a * kBoxValues || det[1].total() != a) {
    throw DetectorError(fmt::format(
        "person detector model '{}': outputs Identity {} / Identity_1 {}, expected [1, {}, 12] "
        "and [1, {}, 1] for a {}x{} input",
        options_.detector_model_path.string(), ShapeText(det[0]), ShapeText(det[1]), a, a, d, d));
  }
  GetLogger("detection")
      ->info("BlazePose: landmark '{}' ({} points, {} px, {}), detector '{}' ({} anchors, {} px)",
             options_.landmark_model_path.string(), nets_->num_landmarks, s,
             nets_->landmark_xnnpack ? "XNNPACK" : "OpenCV DNN",
             options_.detector_model_path.string(), a, d);
}

BlazePoseDetector::~BlazePoseDetector() = default;

std::optional<PersonRoi> BlazePoseDetector::DetectPerson(const cv::Mat& image) {
  const int d = options_.detector_input_px;
  const cv::Matx23d to_image = blazepose::LetterboxToImage(image.size(), d);
  cv::Mat input;
  cv::warpAffine(image, input, to_image, cv::Size(d, d), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, cv::Scalar::all(0));
  cv::Mat blob =
      cv::dnn::blobFromImage(input, 1.0 / 127.5, cv::Size(), cv::Scalar::all(127.5), true, false);
  auto out = Run(nets_->detector, blob, {"Identity", "Identity_1"});
  auto boxes = blazepose::DecodeBoxes(out[0].ptr<float>(), out[1].ptr<float>(), nets_->anchors, d,
                                      options_.min_detection_score);
  boxes = blazepose::WeightedNms(std::move(boxes), options_.nms_iou);
  if (boxes.empty()) return std::nullopt;
  const auto& best = boxes.front();
  const Eigen::Vector2d kp0 =
      Apply(to_image, best.keypoints[0].x() * d - 0.5, best.keypoints[0].y() * d - 0.5);
  const Eigen::Vector2d kp1 =
      Apply(to_image, best.keypoints[1].x() * d - 0.5, best.keypoints[1].y() * d - 0.5);
  return blazepose::RoiFromAlignmentPoints(kp0, kp1, options_.roi_scale);
}

JointDetection BlazePoseDetector::Landmarks(const cv::Mat& image, const PersonRoi& roi) {
  const int s = options_.landmark_input_px;
  const cv::Matx23d to_image = blazepose::CropToImage(roi, s);
  cv::Mat crop;
  cv::warpAffine(image, crop, to_image, cv::Size(s, s), cv::INTER_LINEAR | cv::WARP_INVERSE_MAP,
                 cv::BORDER_CONSTANT, cv::Scalar::all(0));
  // RGB in [0, 1], as blobFromImage(crop, 1 / 255, swapRB) makes it.
  std::vector<std::vector<float>> xnn_out;
  std::vector<cv::Mat> out;
  const float* v = nullptr;
  double presence = 0;
  if (nets_->landmark_xnnpack) {
    cv::cvtColor(crop, nets_->rgb, cv::COLOR_BGR2RGB);
    cv::Mat input(s, s, CV_32FC3, nets_->landmark_xnnpack->input());  // the net's own buffer
    nets_->rgb.convertTo(input, CV_32FC3, 1.0 / 255.0);
    xnn_out = nets_->landmark_xnnpack->Run();
    v = xnn_out[0].data();
    presence = xnn_out[1][0];
  } else {
    cv::Mat blob = cv::dnn::blobFromImage(crop, 1.0 / 255.0, cv::Size(), cv::Scalar(), true, false);
    out = Run(nets_->landmark, blob, {"Identity", "Identity_1"});
    v = out[0].ptr<float>();
    presence = out[1].ptr<float>()[0];
  }

  JointDetection result;
  last_roi_ = roi;
  if (!(presence >= options_.min_presence)) return result;
  // Crop outputs are continuous crop coordinates (0..s); pixel index = x - 0.5.
  auto point = [&](int k) {
    return Apply(to_image, v[k * kValuesPerPoint] - 0.5, v[k * kValuesPerPoint + 1] - 0.5);
  };
  for (int k = 0; k < kNumPoints; ++k) {
    last_landmarks_[k] = {point(k), Sigmoid(v[k * kValuesPerPoint + 3])};
  }
  result.person_found = true;
  result.joints = blazepose::CanonicalFromBlazePose(last_landmarks_);
  result.next_roi = blazepose::RoiFromAlignmentPoints(point(33), point(34), options_.roi_scale);
  return result;
}

JointDetection BlazePoseDetector::Detect(const DetectionRequest& request) {
  const cv::Mat& image = request.image;
  if (image.empty() || image.type() != CV_8UC3) {
    throw DetectorError(fmt::format("blazepose: camera {} frame {}: expected a CV_8UC3 BGR image",
                                    request.camera, request.frame));
  }
  if (request.roi && request.roi->side_px > 1) {
    JointDetection result = Landmarks(image, *request.roi);
    if (result.person_found) return result;
  }
  auto roi = DetectPerson(image);
  JointDetection result;
  if (roi) result = Landmarks(image, *roi);
  result.used_person_detector = true;
  return result;
}

namespace blazepose {

const std::array<const char*, 33> kPointNames = {
    "nose",        "left_eye_inner",  "left_eye",        "left_eye_outer", "right_eye_inner",
    "right_eye",   "right_eye_outer", "left_ear",        "right_ear",      "mouth_left",
    "mouth_right", "left_shoulder",   "right_shoulder",  "left_elbow",     "right_elbow",
    "left_wrist",  "right_wrist",     "left_pinky",      "right_pinky",    "left_index",
    "right_index", "left_thumb",      "right_thumb",     "left_hip",       "right_hip",
    "left_knee",   "right_knee",      "left_ankle",      "right_ankle",    "left_heel",
    "right_heel",  "left_foot_index", "right_foot_index"};

std::vector<Eigen::Vector2d> GenerateAnchors(int input_px) {
  // MediaPipe SsdAnchorsCalculator, pose detection options: 5 layers, strides
  // 8 16 32 32 32, aspect ratio 1 plus one interpolated scale = 2 anchors per
  // layer; consecutive layers of equal stride share one grid.
  const int strides[] = {8, 16, 32, 32, 32};
  const int num_layers = 5;
  std::vector<Eigen::Vector2d> anchors;
  int layer = 0;
  while (layer < num_layers) {
    int per_cell = 0;
    int last = layer;
    while (last < num_layers && strides[last] == strides[layer]) {
      per_cell += 2;
      ++last;
    }
    const int fm = static_cast<int>(std::ceil(static_cast<double>(input_px) / strides[layer]));
    for (int y = 0; y < fm; ++y) {
      for (int x = 0; x < fm; ++x) {
        for (int k = 0; k < per_cell; ++k) {
          anchors.emplace_back((x + 0.5) / fm, (y + 0.5) / fm);
        }
      }
    }
    layer = last;
  }
  return anchors;
}

std::vector<PersonBox> DecodeBoxes(const float* raw, const float* logits,
                                   const std::vector<Eigen::Vector2d>& anchors, int input_px,
                                   double min_score) {
  std::vector<PersonBox> boxes;
  const double scale = input_px;
  for (std::size_t i = 0; i < anchors.size(); ++i) {
    const double score = Sigmoid(std::clamp(static_cast<double>(logits[i]), -100.0, 100.0));
    if (score < min_score) continue;
    const float* r = raw + i * kBoxValues;
    PersonBox b;
    b.score = score;
    b.center = anchors[i] + Eigen::Vector2d(r[0], r[1]) / scale;
    b.size = Eigen::Vector2d(r[2], r[3]) / scale;
    for (int k = 0; k < 4; ++k) {
      b.keypoints[k] = anchors[i] + Eigen::Vector2d(r[4 + 2 * k], r[5 + 2 * k]) / scale;
    }
    boxes.push_back(b);
  }
  return boxes;
}

double IntersectionOverUnion(const PersonBox& a, const PersonBox& b) {
  const Eigen::Vector2d a0 = a.center - a.size / 2, a1 = a.center + a.size / 2;
  const Eigen::Vector2d b0 = b.center - b.size / 2, b1 = b.center + b.size / 2;
  const double w = std::min(a1.x(), b1.x()) - std::max(a0.x(), b0.x());
  const double h = std::min(a1.y(), b1.y()) - std::max(a0.y(), b0.y());
  if (w <= 0 || h <= 0) return 0;
  const double inter = w * h;
  const double uni = a.size.prod() + b.size.prod() - inter;
  return uni > 0 ? inter / uni : 0;
}

std::vector<PersonBox> WeightedNms(std::vector<PersonBox> boxes, double iou_threshold) {
  std::sort(boxes.begin(), boxes.end(),
            [](const PersonBox& a, const PersonBox& b) { return a.score > b.score; });
  std::vector<PersonBox> result;
  std::vector<bool> used(boxes.size(), false);
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    if (used[i]) continue;
    PersonBox sum;
    for (auto& k : sum.keypoints) k.setZero();
    sum.score = boxes[i].score;
    double total = 0;
    for (std::size_t j = i; j < boxes.size(); ++j) {
      if (used[j] || (j != i && IntersectionOverUnion(boxes[i], boxes[j]) <= iou_threshold)) {
        continue;
      }
      used[j] = true;
      const double w = boxes[j].score;
      total += w;
      sum.center += w * boxes[j].center;
      sum.size += w * boxes[j].size;
      for (int k = 0; k < 4; ++k) sum.keypoints[k] += w * boxes[j].keypoints[k];
    }
    sum.center /= total;
    sum.size /= total;
    for (auto& k : sum.keypoints) k /= total;
    result.push_back(sum);
  }
  return result;
}

PersonRoi RoiFromAlignmentPoints(const Eigen::Vector2d& center_px, const Eigen::Vector2d& scale_px,
                                 double roi_scale) {
  PersonRoi roi;
  roi.center_px = center_px;
  const Eigen::Vector2d d = scale_px - center_px;
  roi.side_px = 2.0 * d.norm() * roi_scale;
  // MediaPipe: rotation = target angle (90 deg) - atan2(-dy, dx), y down.
  roi.rotation_rad = NormalizeRadians(std::numbers::pi / 2 - std::atan2(-d.y(), d.x()));
  return roi;
}

std::optional<PersonRoi> RoiFromWorldJoints(
    const Camera& camera, const std::array<Eigen::Vector3d, kNumCanonicalJoints>& joints_world,
    double roi_scale) {
  std::array<Joint2d, kNumCanonicalJoints> projected{};
  for (int k = 0; k < kNumCanonicalJoints; ++k) {
    if (const auto uv = camera.Project(joints_world[k])) {
      projected[k].uv_px = *uv;
      projected[k].confidence = 1;
    }
  }
  return RoiFromJoints(projected, roi_scale);
}

std::optional<PersonRoi> RoiFromJoints(const std::array<Joint2d, kNumCanonicalJoints>& joints,
                                       double roi_scale) {
  const Joint2d& pelvis = joints[static_cast<int>(CanonicalJoint::kPelvis)];
  const Joint2d& neck = joints[static_cast<int>(CanonicalJoint::kNeck)];
  if (pelvis.confidence <= 0 || neck.confidence <= 0) return std::nullopt;
  double radius = 0;
  for (const auto& j : joints) {
    if (j.confidence > 0) radius = std::max(radius, (j.uv_px - pelvis.uv_px).norm());
  }
  const Eigen::Vector2d up = neck.uv_px - pelvis.uv_px;
  if (up.norm() < 1e-6) return std::nullopt;
  // A point straight "up" from the pelvis at the body's radius, as the
  // detector's scale keypoint.
  return RoiFromAlignmentPoints(pelvis.uv_px, pelvis.uv_px + up.normalized() * radius, roi_scale);
}

cv::Matx23d CropToImage(const PersonRoi& roi, int crop_px) {
  // Continuous coordinates: image = c + R(theta) (crop / crop_px - 0.5) side.
  const double c = std::cos(roi.rotation_rad), s = std::sin(roi.rotation_rad);
  const double k = roi.side_px / crop_px;
  const cv::Matx22d a(c * k, -s * k, s * k, c * k);
  const cv::Vec2d centre(roi.center_px.x() + 0.5, roi.center_px.y() + 0.5);
  const cv::Vec2d b = centre - a * cv::Vec2d(crop_px / 2.0, crop_px / 2.0);
  return ContinuousToIndex(a, b);
}

cv::Matx23d LetterboxToImage(const cv::Size& image_size, int input_px) {
  const double k = std::max(image_size.width, image_size.height) / static_cast<double>(input_px);
  // Continuous: image = k (input - pad), pad centring the scaled image.
  const double pad_x = (input_px - image_size.width / k) / 2;
  const double pad_y = (input_px - image_size.height / k) / 2;
  const cv::Matx22d a(k, 0, 0, k);
  return ContinuousToIndex(a, cv::Vec2d(-k * pad_x, -k * pad_y));
}

std::array<Joint2d, kNumCanonicalJoints> CanonicalFromBlazePose(const std::array<Joint2d, 33>& p) {
  auto mix = [](const Joint2d& a, const Joint2d& b, double t) {
    return Joint2d{(1 - t) * a.uv_px + t * b.uv_px, std::min(a.confidence, b.confidence)};
  };
  std::array<Joint2d, kNumCanonicalJoints> j{};
  auto set = [&](CanonicalJoint c, const Joint2d& v) { j[static_cast<int>(c)] = v; };
  const Joint2d pelvis = mix(p[23], p[24], 0.5);
  const Joint2d neck = mix(p[11], p[12], 0.5);
  set(CanonicalJoint::kPelvis, pelvis);
  set(CanonicalJoint::kSpine, mix(pelvis, neck, 1.0 / 3));
  set(CanonicalJoint::kChest, mix(pelvis, neck, 2.0 / 3));
  set(CanonicalJoint::kNeck, neck);
  set(CanonicalJoint::kHead, mix(p[7], p[8], 0.5));
  set(CanonicalJoint::kLShoulder, p[11]);
  set(CanonicalJoint::kLElbow, p[13]);
  set(CanonicalJoint::kLWrist, p[15]);
  set(CanonicalJoint::kRShoulder, p[12]);
  set(CanonicalJoint::kRElbow, p[14]);
  set(CanonicalJoint::kRWrist, p[16]);
  set(CanonicalJoint::kLHip, p[23]);
  set(CanonicalJoint::kLKnee, p[25]);
  set(CanonicalJoint::kLAnkle, p[27]);
  set(CanonicalJoint::kLToe, p[31]);
  set(CanonicalJoint::kRHip, p[24]);
  set(CanonicalJoint::kRKnee, p[26]);
  set(CanonicalJoint::kRAnkle, p[28]);
  set(CanonicalJoint::kRToe, p[32]);
  return j;
}

}  // namespace blazepose
}  // namespace stagecap
