#pragma once
// Calibration boards and their detection in images.
//
// Board frame: origin at the first inner corner, x along the rows of corners
// (the `cols` direction), y along the columns, z = x cross y (into the board
// when it is seen from its printed side), metres. Object points are
// (i * square_m, j * square_m, 0) for corner (row j, column i).
//
// - kChessboard: `cols` x `rows` INNER corners (OpenCV's patternSize), e.g.
//   the Pose2Sim board has 4 x 7 inner corners of 60 mm squares. A chessboard
//   detection is all corners or nothing. Its corner order can flip by 180
//   degrees between views of a symmetric board (both counts even or both
//   odd), so multi-view extrinsics prefer ChArUco boards.
// - kCharuco: `cols` x `rows` SQUARES (OpenCV's CharucoBoard squaresX,
//   squaresY), markers of `marker_m` from `dictionary`; it has
//   (cols - 1) x (rows - 1) inner corners, each with a stable id, and partial
//   views are usable.
//
// Corner pixels are image coordinates (origin at the centre of the top-left
// pixel), refined to sub-pixel accuracy.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace stagecap {

enum class BoardType { kChessboard, kCharuco };

struct BoardOptions {
  BoardType type = BoardType::kChessboard;
  int cols = 9;  // chessboard: inner corners per row; charuco: squares per row
  int rows = 6;  // chessboard: inner corners per column; charuco: squares per column
  double square_m = 0.025;
  double marker_m = 0.0;              // charuco only; 0 = 0.75 * square_m
  std::string dictionary = "4x4_50";  // charuco only: 4x4_50 .. 7x7_1000, aruco_original
  bool Check() const;

  int NumCorners() const;  // inner corners of the whole board
  int CornerCols() const;  // inner corners per row
  // Object point of corner `id` (ids row-major over inner corners), board frame, metres.
  Eigen::Vector3d ObjectPoint(int id) const;
  double MarkerLength() const { return marker_m > 0 ? marker_m : 0.75 * square_m; }
  // One line: "chessboard 9x6 inner corners, square 25 mm".
  std::string Describe() const;
};

BoardType ParseBoardType(const std::string& name);  // "chessboard" | "charuco"; throws
const char* BoardTypeName(BoardType type);

// Reads a board YAML:
//   board: {type: charuco, cols: 8, rows: 6, square_m: 0.04, marker_m: 0.03, dictionary: 4x4_50}
// (the `board:` level is optional). Missing keys keep `defaults`. Throws
// std::runtime_error naming the file and key.
BoardOptions ReadBoardYaml(const std::filesystem::path& path, const BoardOptions& defaults = {});
// The YAML of a board (what ReadBoardYaml reads), e.g. to print the defaults.
std::string FormatBoardYaml(const BoardOptions& board);

struct BoardDetection {
  bool found = false;
  std::string reason;               // why not found (or a warning), for the report
  std::vector<int> ids;             // corner ids (ObjectPoint), parallel to corners
  std::vector<Eigen::Vector2d> uv;  // pixels, sub-pixel
  cv::Size image_size;
};

struct BoardDetectionOptions {
  // Detection runs on an image downscaled to at most this many pixels on the
  // long side (speed); corners are then refined on the full image.
  int max_detection_side_px = 1280;
  int min_charuco_corners = 6;  // fewer ChArUco corners count as "not found"
  bool Check() const;
};

// Detects the board in a BGR or grey image. Never throws on "not found":
// returns found = false and a reason.
BoardDetection DetectBoard(const cv::Mat& image, const BoardOptions& board,
                           const BoardDetectionOptions& options = {});

// A picture of the board (white margin of one square), `px_per_square` pixels
// per square, CV_8U; also returns the affine map from board coordinates
// (x, y metres) to picture pixels. For printing and for the simulator.
cv::Mat DrawBoard(const BoardOptions& board, int px_per_square,
                  Eigen::Matrix<double, 2, 3>* picture_from_board);

}  // namespace stagecap
