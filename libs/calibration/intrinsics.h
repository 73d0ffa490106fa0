#pragma once
// Intrinsic calibration of one camera from board views (images or video).
//
// Pipeline: detect the board in every image (board.h); views without a board
// are listed with the reason and skipped; OpenCV's calibrateCamera (pinhole,
// radial-tangential [k1, k2, p1, p2(, k3)]) or cv::fisheye::calibrate
// (equidistant [k1..k4]) on the detected views; views whose
// RMS reprojection error exceeds max(outlier_factor * median, outlier_min_px)
// are rejected one at a time (worst first) and the calibration repeated.
// Result: a Camera (name, size, K, distortion; cam_from_world = identity),
// the overall RMS (px), per-view RMS and the coverage of the image by the
// detected corners (fraction of a coverage_grid x coverage_grid grid of cells
// that hold at least one corner).
//
// Fewer than `min_views` usable views throws CalibrationError (clear message
// with the counts), never a degenerate calibration.

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "calibration/board.h"
#include "core/calibration_io.h"  // CalibrationError
#include "core/camera.h"

namespace stagecap {

struct IntrinsicsOptions {
  int min_views = 3;                 // usable views needed, >= 1
  int radial = 2;                    // radial coefficients estimated: 0..3 (k1, k2, k3)
  bool zero_tangential = false;      // p1 = p2 = 0
  bool fix_aspect_ratio = false;     // fx = fy
  bool fix_principal_point = false;  // at the image centre
  // OpenCV's equidistant fisheye model [k1..k4] (cv::fisheye::calibrate)
  // instead of the pinhole one; radial/tangential/aspect options do not apply.
  bool fisheye = false;
  double outlier_factor = 3.0;  // > 1
  double outlier_min_px = 1.0;  // never reject views below this RMS, > 0
  int coverage_grid = 10;       // cells per side, >= 2
  bool Check() const;
};

// One image (or video frame) and what was found in it.
struct BoardView {
  std::string source;  // file name or "video.mp4#frame 120"
  BoardDetection detection;
};

struct ViewResidual {
  std::string source;
  int corners = 0;
  double rms_px = 0;
  bool rejected = false;  // outlier, not used in the final calibration
  Rigid3d cam_from_board;
};

struct IntrinsicsResult {
  Camera camera;
  double rms_px = 0;                                         // over the views used
  std::vector<ViewResidual> views;                           // views with a board
  std::vector<std::pair<std::string, std::string>> skipped;  // (source, reason): no board
  double coverage = 0;                                       // [0, 1]
  // One-sigma uncertainties of fx, fy, cx, cy (px) from the calibration's covariance.
  std::array<double, 4> sigma_fx_fy_cx_cy{};
  int used_views = 0;
};

// Calibrates from views (all of one camera, images of `image_size`).
// Throws CalibrationError with fewer than options.min_views usable views.
IntrinsicsResult CalibrateIntrinsics(const std::string& camera_name,
                                     const std::vector<BoardView>& views, const BoardOptions& board,
                                     const IntrinsicsOptions& options);

// RMS reprojection error (px) of the views with the intrinsics of `camera`
// held fixed (only each view's board pose is fitted): how well a given
// calibration, e.g. a reference, explains these images.
double EvaluateIntrinsics(const Camera& camera, const std::vector<BoardView>& views,
                          const BoardOptions& board);

// Detects the board in image files (sorted by name: *.jpg, *.jpeg, *.png,
// *.bmp, *.tif in `dir`, or the files given). Unreadable files are skipped
// views with a reason.
std::vector<BoardView> DetectBoardInImages(const std::vector<std::filesystem::path>& files,
                                           const BoardOptions& board,
                                           const BoardDetectionOptions& options = {});
std::vector<std::filesystem::path> ListImages(const std::filesystem::path& dir);

struct FrameSelectionOptions {
  int max_views = 40;  // views kept, >= 1
  int step = 5;        // examine every step-th frame, >= 1
  // A view is kept when its corner layout differs from every kept view: the
  // mean displacement of corresponding corners exceeds this fraction of the
  // image diagonal.
  double min_change = 0.04;  // > 0
  bool Check() const;
};

// Automatic frame selection from a video: every `step`-th frame is examined,
// frames with the board whose corners moved enough from all kept frames are
// kept (at most max_views, spread over the video). Frames without a board
// are counted, not listed. Throws CalibrationError when the video cannot be
// opened.
std::vector<BoardView> SelectVideoFrames(const std::filesystem::path& video,
                                         const BoardOptions& board,
                                         const FrameSelectionOptions& options,
                                         const BoardDetectionOptions& detection = {},
                                         int* frames_without_board = nullptr);

// The text report: camera, RMS, per-view table, skipped views, coverage.
std::string FormatIntrinsicsReport(const IntrinsicsResult& result);

}  // namespace stagecap
