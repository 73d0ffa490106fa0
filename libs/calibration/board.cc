#include "calibration/board.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <Eigen/QR>
#include <fmt/format.h>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <yaml-cpp/yaml.h>

#include "core/check.h"

namespace stagecap {
namespace {

cv::Ptr<cv::aruco::Dictionary> Dictionary(const std::string& name) {
  static const std::map<std::string, cv::aruco::PREDEFINED_DICTIONARY_NAME> kNames = {
      {"4x4_50", cv::aruco::DICT_4X4_50},
      {"4x4_100", cv::aruco::DICT_4X4_100},
      {"4x4_250", cv::aruco::DICT_4X4_250},
      {"4x4_1000", cv::aruco::DICT_4X4_1000},
      {"5x5_50", cv::aruco::DICT_5X5_50},
      {"5x5_100", cv::aruco::DICT_5X5_100},
      {"5x5_250", cv::aruco::DICT_5X5_250},
      {"5x5_1000", cv::aruco::DICT_5X5_1000},
      {"6x6_50", cv::aruco::DICT_6X6_50},
      {"6x6_100", cv::aruco::DICT_6X6_100},
      {"6x6_250", cv::aruco::DICT_6X6_250},
      {"6x6_1000", cv::aruco::DICT_6X6_1000},
      {"7x7_50", cv::aruco::DICT_7X7_50},
      {"7x7_100", cv::aruco::DICT_7X7_100},
      {"7x7_250", cv::aruco::DICT_7X7_250},
      {"7x7_1000", cv::aruco::DICT_7X7_1000},
      {"aruco_original", cv::aruco::DICT_ARUCO_ORIGINAL},
  };
  const auto it = kNames.find(name);
  if (it == kNames.end()) {
    throw std::runtime_error(fmt::format(
        "board dictionary '{}' is not one of 4x4_50 .. 7x7_1000, aruco_original", name));
  }
  return cv::aruco::getPredefinedDictionary(it->second);
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharuco(const BoardOptions& b) {
  return cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.square_m),
                                         static_cast<float>(b.MarkerLength()),
                                         Dictionary(b.dictionary));
}

// Smallest distance between neighbouring corners, pixels (sets the sub-pixel window).
double MinNeighbourDistance(const std::vector<cv::Point2f>& pts) {
  double best = 1e9;
  for (size_t i = 0; i < pts.size(); ++i) {
    for (size_t j = i + 1; j < pts.size(); ++j) {
      best = std::min(best, static_cast<double>(cv::norm(pts[i] - pts[j])));
    }
  }
  return best;
}

void RefineCorners(const cv::Mat& grey, std::vector<cv::Point2f>& pts) {
  if (pts.empty()) return;
  const double d = MinNeighbourDistance(pts);
  const int win = std::clamp(static_cast<int>(d * 0.3), 2, 11);
  cv::cornerSubPix(grey, pts, cv::Size(win, win), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
}

}  // namespace

bool BoardOptions::Check() const {
  if (square_m <= 0) return false;
  if (type == BoardType::kChessboard) return cols >= 2 && rows >= 2;
  return cols >= 3 && rows >= 3 && MarkerLength() < square_m;
}

int BoardOptions::CornerCols() const { return type == BoardType::kChessboard ? cols : cols - 1; }

int BoardOptions::NumCorners() const {
  return type == BoardType::kChessboard ? cols * rows : (cols - 1) * (rows - 1);
}

Eigen::Vector3d BoardOptions::ObjectPoint(int id) const {
  STAGECAP_CHECK(id >= 0 && id < NumCorners());
  const int n = CornerCols();
  return {(id % n) * square_m, (id / n) * square_m, 0.0};
}

std::string BoardOptions::Describe() const {
  if (type == BoardType::kChessboard) {
    return fmt::format("chessboard {}x{} inner corners, square {:.1f} mm", cols, rows,
                       square_m * 1e3);
  }
  return fmt::format("charuco {}x{} squares, square {:.1f} mm, marker {:.1f} mm, dictionary {}",
                     cols, rows, square_m * 1e3, MarkerLength() * 1e3, dictionary);
}

BoardType ParseBoardType(const std::string& name) {
  if (name == "chessboard" || name == "checkerboard") return BoardType::kChessboard;
  if (name == "charuco") return BoardType::kCharuco;
  throw std::runtime_error(fmt::format("board type '{}' is not chessboard or charuco", name));
}

const char* BoardTypeName(BoardType type) {
  return type == BoardType::kChessboard ? "chessboard" : "charuco";
}

BoardOptions ReadBoardYaml(const std::filesystem::path& path, const BoardOptions& defaults) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path.string());
  } catch (const std::exception& e) {
    throw std::runtime_error(
        fmt::format("{}: cannot read board YAML: {}", path.string(), e.what()));
  }
  if (!root.IsMap() || (root["board"] && !root["board"].IsMap()))
    throw std::runtime_error(fmt::format("{}: expected a map (board: {{type, cols, ...}})", path.string()));
  YAML::Node node = root["board"] ? root["board"] : root;
  BoardOptions b = defaults;
  for (const auto& kv : node) {
    std::string key = "?";
    try {
      key = kv.first.as<std::string>();
      if (key == "type") {
        b.type = ParseBoardType(kv.second.as<std::string>());
      } else if (key == "cols") {
        b.cols = kv.second.as<int>();
      } else if (key == "rows") {
        b.rows = kv.second.as<int>();
      } else if (key == "square_m") {
        b.square_m = kv.second.as<double>();
      } else if (key == "marker_m") {
        b.marker_m = kv.second.as<double>();
      } else if (key == "dictionary") {
        b.dictionary = kv.second.as<std::string>();
      } else {
        throw std::runtime_error("unknown key");
      }
    } catch (const std::exception& e) {
      throw std::runtime_error(fmt::format("{}: board.{}: {}", path.string(), key, e.what()));
    }
  }
  if (!b.Check()) {
    throw std::runtime_error(fmt::format("{}: invalid board ({})", path.string(), b.Describe()));
  }
  return b;
}

std::string FormatBoardYaml(const BoardOptions& b) {
  std::string s = fmt::format(
      "board:\n  type: {}   # chessboard (cols x rows inner corners) | charuco (cols x rows "
      "squares)\n  cols: {}\n  rows: {}\n  square_m: {}\n",
      BoardTypeName(b.type), b.cols, b.rows, b.square_m);
  if (b.type == BoardType::kCharuco) {
    s += fmt::format("  marker_m: {}\n  dictionary: {}\n", b.MarkerLength(), b.dictionary);
  }
  return s;
}

bool BoardDetectionOptions::Check() const {
  return max_detection_side_px >= 320 && min_charuco_corners >= 4;
}

BoardDetection DetectBoard(const cv::Mat& image, const BoardOptions& board,
                           const BoardDetectionOptions& options) {
  STAGECAP_CHECK(board.Check() && options.Check());
  BoardDetection det;
  det.image_size = image.size();
  if (image.empty()) {
    det.reason = "empty image";
    return det;
  }
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  } else {
    grey = image;
  }
  const int side = std::max(grey.cols, grey.rows);
  const double scale =
      side > options.max_detection_side_px ? double(options.max_detection_side_px) / side : 1.0;
  cv::Mat small = grey;
  if (scale < 1.0) cv::resize(grey, small, cv::Size(), scale, scale, cv::INTER_AREA);

  std::vector<cv::Point2f> pts;
  if (board.type == BoardType::kChessboard) {
    const cv::Size pattern(board.cols, board.rows);
    bool ok = cv::findChessboardCorners(
        small, pattern, pts,
        cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
    if (!ok) {
      pts.clear();
      ok = cv::findChessboardCornersSB(small, pattern, pts, cv::CALIB_CB_EXHAUSTIVE);
    }
    if (!ok) {
      det.reason = fmt::format("no {}x{} chessboard found", board.cols, board.rows);
      return det;
    }
    for (auto& p : pts) p *= static_cast<float>(1.0 / scale);
    // Map the detection-image pixel grid back (pixel centres): u_full = (u_small + 0.5) / s - 0.5.
    if (scale < 1.0) {
      for (auto& p : pts)
        p += cv::Point2f(static_cast<float>(0.5 / scale - 0.5),
                         static_cast<float>(0.5 / scale - 0.5));
    }
    RefineCorners(grey, pts);
    for (int i = 0; i < static_cast<int>(pts.size()); ++i) det.ids.push_back(i);
  } else {
    const cv::Ptr<cv::aruco::CharucoBoard> cb = MakeCharuco(board);
    std::vector<std::vector<cv::Point2f>> marker_corners, rejected;
    std::vector<int> marker_ids;
    cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
    cv::aruco::detectMarkers(small, cb->dictionary, marker_corners, marker_ids, params, rejected);
    if (marker_ids.empty()) {
      det.reason = fmt::format("no ArUco marker of dictionary {} found", board.dictionary);
      return det;
    }
    const float inv = static_cast<float>(1.0 / scale);
    const cv::Point2f shift(static_cast<float>(0.5 / scale - 0.5),
                            static_cast<float>(0.5 / scale - 0.5));
    for (auto& m : marker_corners) {
      for (auto& p : m) p = p * inv + shift;
    }
    std::vector<int> ids;
    cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, grey, cb, pts, ids);
    if (static_cast<int>(ids.size()) < options.min_charuco_corners) {
      det.reason = fmt::format("{} markers but only {} ChArUco corners (need {})",
                               marker_ids.size(), ids.size(), options.min_charuco_corners);
      return det;
    }
    RefineCorners(grey, pts);
    det.ids = ids;
  }
  det.found = true;
  det.uv.reserve(pts.size());
  for (const auto& p : pts) det.uv.emplace_back(p.x, p.y);
  return det;
}

cv::Mat DrawBoard(const BoardOptions& board, int px_per_square,
                  Eigen::Matrix<double, 2, 3>* picture_from_board) {
  STAGECAP_CHECK(board.Check() && px_per_square >= 8);
  const int s = px_per_square;
  if (board.type == BoardType::kChessboard) {
    // (cols + 1) x (rows + 1) squares with a margin of one square.
    const int w = (board.cols + 3) * s, h = (board.rows + 3) * s;
    cv::Mat img(h, w, CV_8U, cv::Scalar(255));
    for (int j = 0; j < board.rows + 1; ++j) {
      for (int i = 0; i < board.cols + 1; ++i) {
        if ((i + j) % 2 == 0) {
          img(cv::Rect((i + 1) * s, (j + 1) * s, s, s)).setTo(0);
        }
      }
    }
    // First inner corner at pixel edge (2 s, 2 s) = pixel-centre coordinates 2 s - 0.5.
    if (picture_from_board != nullptr) {
      const double k = s / board.square_m;
      *picture_from_board << k, 0, 2 * s - 0.5, 0, k, 2 * s - 0.5;
    }
    return img;
  }
  const cv::Ptr<cv::aruco::CharucoBoard> cb = MakeCharuco(board);
  cv::Mat inner;
  cb->draw(cv::Size(board.cols * s, board.rows * s), inner, 0, 1);
  cv::Mat img(board.rows * s + 2 * s, board.cols * s + 2 * s, CV_8U, cv::Scalar(255));
  inner.copyTo(img(cv::Rect(s, s, inner.cols, inner.rows)));
  // Where corner 0 is in the picture depends on OpenCV's drawing convention:
  // measure it on the picture itself (exact for a frontal, undistorted view).
  if (picture_from_board != nullptr) {
    const BoardDetection det = DetectBoard(img, board, {std::max(img.cols, img.rows), 4});
    STAGECAP_CHECK_MSG(det.found, "ChArUco board not found in its own drawing: {}", det.reason);
    Eigen::MatrixXd a(det.ids.size(), 3), b(det.ids.size(), 2);
    for (size_t k = 0; k < det.ids.size(); ++k) {
      const Eigen::Vector3d p = board.ObjectPoint(det.ids[k]);
      a.row(k) << p.x(), p.y(), 1.0;
      b.row(k) = det.uv[k].transpose();
    }
    const Eigen::MatrixXd x = a.colPivHouseholderQr().solve(b);  // 3x2
    *picture_from_board = x.transpose();
    // Snap to the drawing's exact grid (the detection is accurate to ~0.05 px).
    const double k = s / board.square_m;
    for (int r = 0; r < 2; ++r) {
      for (int c = 0; c < 2; ++c) {
        double& v = (*picture_from_board)(r, c);
        v = std::abs(v) < 0.5 * k ? 0.0 : (v > 0 ? k : -k);
      }
      double& t = (*picture_from_board)(r, 2);
      t = std::round(t + 0.5) - 0.5;
    }
  }
  return img;
}

}  // namespace stagecap
