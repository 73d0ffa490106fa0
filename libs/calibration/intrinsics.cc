#include "calibration/intrinsics.h"

#include <algorithm>
#include <cmath>
#include <set>

#include <fmt/format.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "core/check.h"
#include "core/logging.h"

namespace stagecap {
namespace {

namespace fs = std::filesystem;

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct CvViews {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
};

CvViews ToCv(const std::vector<const BoardView*>& views, const BoardOptions& board) {
  CvViews out;
  for (const BoardView* v : views) {
    std::vector<cv::Point3f> o;
    std::vector<cv::Point2f> i;
    for (size_t k = 0; k < v->detection.ids.size(); ++k) {
      const Eigen::Vector3d p = board.ObjectPoint(v->detection.ids[k]);
      o.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
      i.emplace_back(static_cast<float>(v->detection.uv[k].x()),
                     static_cast<float>(v->detection.uv[k].y()));
    }
    out.object.push_back(std::move(o));
    out.image.push_back(std::move(i));
  }
  return out;
}

}  // namespace

bool IntrinsicsOptions::Check() const {
  return min_views >= 1 && radial >= 0 && radial <= 3 && outlier_factor > 1 && outlier_min_px > 0 &&
         coverage_grid >= 2;
}

bool FrameSelectionOptions::Check() const { return max_views >= 1 && step >= 1 && min_change > 0; }

IntrinsicsResult CalibrateIntrinsics(const std::string& camera_name,
                                     const std::vector<BoardView>& views, const BoardOptions& board,
                                     const IntrinsicsOptions& options) {
  STAGECAP_CHECK(options.Check() && board.Check());
  auto log = GetLogger("calibration");
  IntrinsicsResult result;
  std::vector<const BoardView*> usable;
  cv::Size size;
  for (const BoardView& v : views) {
    if (!v.detection.found) {
      result.skipped.emplace_back(v.source, v.detection.reason);
      continue;
    }
    // A ChArUco view whose corners are (nearly) collinear cannot constrain a homography.
    if (v.detection.ids.size() < 4) {
      result.skipped.emplace_back(v.source, "fewer than 4 corners");
      continue;
    }
    if (size.width == 0) size = v.detection.image_size;
    if (v.detection.image_size != size) {
      result.skipped.emplace_back(
          v.source, fmt::format("image size {}x{} differs from {}x{}", v.detection.image_size.width,
                                v.detection.image_size.height, size.width, size.height));
      continue;
    }
    usable.push_back(&v);
  }
  for (const auto& [source, reason] : result.skipped) {
    log->warn("{}: {}: skipped: {}", camera_name, source, reason);
  }
  if (static_cast<int>(usable.size()) < options.min_views) {
    throw CalibrationError(fmt::format(
        "{}: only {} of {} views show the board ({}); intrinsics need at least {} (see the "
        "skipped views above; check the board parameters)",
        camera_name, usable.size(), views.size(), board.Describe(), options.min_views));
  }
  int flags = 0;
  if (options.radial < 3) flags |= cv::CALIB_FIX_K3;
  if (options.radial < 2) flags |= cv::CALIB_FIX_K2;
  if (options.radial < 1) flags |= cv::CALIB_FIX_K1;
  if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  if (options.fix_aspect_ratio) flags |= cv::CALIB_FIX_ASPECT_RATIO;
  if (options.fix_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;

  std::vector<bool> rejected(usable.size(), false);
  cv::Mat K, D;
  std::vector<cv::Mat> rvecs, tvecs;
  std::vector<double> per_view(usable.size(), 0.0);
  cv::Mat std_intr;
  for (;;) {
    std::vector<const BoardView*> active;
    std::vector<size_t> active_index;
    for (size_t i = 0; i < usable.size(); ++i) {
      if (!rejected[i]) {
        active.push_back(usable[i]);
        active_index.push_back(i);
      }
    }
    CvViews cv_views = ToCv(active, board);
    K = cv::Mat::eye(3, 3, CV_64F);
    if (options.fix_aspect_ratio) K.at<double>(0, 0) = K.at<double>(1, 1) = 1.0;
    if (options.fisheye) {
      // Equidistant model [k1..k4]; per-view RMS from its own projection.
      D = cv::Mat::zeros(4, 1, CV_64F);
      int fflags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
      if (options.fix_principal_point) fflags |= cv::fisheye::CALIB_FIX_PRINCIPAL_POINT;
      rvecs.clear();
      tvecs.clear();
      cv::fisheye::calibrate(
          cv_views.object, cv_views.image, size, K, D, rvecs, tvecs, fflags,
          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-10));
      std_intr = cv::Mat::zeros(4, 1, CV_64F);  // not estimated by cv::fisheye
      for (size_t a = 0; a < active.size(); ++a) {
        std::vector<cv::Point2f> proj;
        cv::fisheye::projectPoints(cv_views.object[a], proj, rvecs[a], tvecs[a], K, D);
        double sum2 = 0;
        for (size_t i = 0; i < proj.size(); ++i) {
          const cv::Point2f e = proj[i] - cv_views.image[a][i];
          sum2 += e.dot(e);
        }
        per_view[active_index[a]] = std::sqrt(sum2 / std::max<size_t>(1, proj.size()));
      }
    } else {
      D = cv::Mat::zeros(5, 1, CV_64F);
      cv::Mat std_extr, per_view_err;
      cv::calibrateCamera(cv_views.object, cv_views.image, size, K, D, rvecs, tvecs, std_intr,
                          std_extr, per_view_err, flags);
      for (size_t a = 0; a < active.size(); ++a) {
        per_view[active_index[a]] = per_view_err.at<double>(static_cast<int>(a));
      }
    }
    // Outliers: the worst view above the threshold, one at a time.
    std::vector<double> errs;
    for (size_t a = 0; a < active.size(); ++a) errs.push_back(per_view[active_index[a]]);
    const double threshold =
        std::max(options.outlier_factor * Median(errs), options.outlier_min_px);
    size_t worst = active.size();
    for (size_t a = 0; a < active.size(); ++a) {
      if (errs[a] > threshold && (worst == active.size() || errs[a] > errs[worst])) worst = a;
    }
    if (worst == active.size() || static_cast<int>(active.size()) <= options.min_views) {
      // Final: fill in the views.
      double sum2 = 0;
      int n = 0;
      std::vector<bool> in_grid(options.coverage_grid * options.coverage_grid, false);
      for (size_t i = 0, a = 0; i < usable.size(); ++i) {
        ViewResidual r;
        r.source = usable[i]->source;
        r.corners = static_cast<int>(usable[i]->detection.ids.size());
        r.rejected = rejected[i];
        r.rms_px = per_view[i];
        if (!rejected[i]) {
          const cv::Mat& rv = rvecs[a];
          const cv::Mat& tv = tvecs[a];
          r.cam_from_board = Rigid3d::FromRodrigues(
              Eigen::Vector3d(rv.at<double>(0), rv.at<double>(1), rv.at<double>(2)),
              Eigen::Vector3d(tv.at<double>(0), tv.at<double>(1), tv.at<double>(2)));
          sum2 += per_view[i] * per_view[i] * r.corners;
          n += r.corners;
          for (const Eigen::Vector2d& uv : usable[i]->detection.uv) {
            const int gx = std::clamp(static_cast<int>(uv.x() / size.width * options.coverage_grid),
                                      0, options.coverage_grid - 1);
            const int gy =
                std::clamp(static_cast<int>(uv.y() / size.height * options.coverage_grid), 0,
                           options.coverage_grid - 1);
            in_grid[gy * options.coverage_grid + gx] = true;
          }
          ++a;
        }
        result.views.push_back(r);
      }
      result.rms_px = n > 0 ? std::sqrt(sum2 / n) : 0;
      result.coverage =
          static_cast<double>(std::count(in_grid.begin(), in_grid.end(), true)) / in_grid.size();
      result.used_views = static_cast<int>(active.size());
      for (int i = 0; i < 4; ++i) result.sigma_fx_fy_cx_cy[i] = std_intr.at<double>(i);
      break;
    }
    log->info("{}: {}: rejected as an outlier ({:.2f} px > {:.2f} px)", camera_name,
              active[worst]->source, errs[worst], threshold);
    rejected[active_index[worst]] = true;
  }
  Camera& cam = result.camera;
  cam.name = camera_name;
  cam.width = size.width;
  cam.height = size.height;
  cam.fx = K.at<double>(0, 0);
  cam.fy = K.at<double>(1, 1);
  cam.cx = K.at<double>(0, 2);
  cam.cy = K.at<double>(1, 2);
  cam.model = options.fisheye ? CameraModel::kFisheye : CameraModel::kOpenCv;
  cam.distortion = {};
  for (int i = 0; i < D.rows * D.cols && i < 5; ++i) cam.distortion[i] = D.at<double>(i);
  return result;
}

double EvaluateIntrinsics(const Camera& camera, const std::vector<BoardView>& views,
                          const BoardOptions& board) {
  // Any lens model: PnP on the undistorted plane, errors in distorted pixels.
  const cv::Mat k = cv::Mat::eye(3, 3, CV_64F);
  double sum2 = 0;
  int n = 0;
  for (const BoardView& v : views) {
    if (!v.detection.found || v.detection.ids.size() < 4) continue;
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> xn;
    for (size_t i = 0; i < v.detection.ids.size(); ++i) {
      const Eigen::Vector3d p = board.ObjectPoint(v.detection.ids[i]);
      const Eigen::Vector2d q = camera.NormalizedFromImage(v.detection.uv[i]);
      obj.emplace_back(p.x(), p.y(), p.z());
      xn.emplace_back(q.x(), q.y());
    }
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(obj, xn, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE)) continue;
    cv::solvePnPRefineLM(obj, xn, k, cv::noArray(), rvec, tvec);
    const Rigid3d cam_from_board = Rigid3d::FromRodrigues(
        Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)),
        Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
    for (size_t i = 0; i < obj.size(); ++i) {
      const Eigen::Vector3d p_cam = cam_from_board * board.ObjectPoint(v.detection.ids[i]);
      if (p_cam.z() <= Camera::kMinDepthM) continue;
      sum2 += (camera.ImageFromCam(p_cam) - v.detection.uv[i]).squaredNorm();
      ++n;
    }
  }
  return n > 0 ? std::sqrt(sum2 / n) : 0.0;
}

std::vector<fs::path> ListImages(const fs::path& dir) {
  static const std::set<std::string> kExt = {".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff"};
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw CalibrationError(fmt::format("{}: not a directory of images", dir.string()));
  }
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    std::string ext = e.path().extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
    if (e.is_regular_file() && kExt.count(ext)) files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

std::vector<BoardView> DetectBoardInImages(const std::vector<fs::path>& files,
                                           const BoardOptions& board,
                                           const BoardDetectionOptions& options) {
  std::vector<BoardView> views;
  for (const fs::path& f : files) {
    BoardView v;
    v.source = f.filename().string();
    const cv::Mat img = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    if (img.empty()) {
      v.detection.reason = "cannot read the image";
    } else {
      v.detection = DetectBoard(img, board, options);
    }
    views.push_back(std::move(v));
  }
  return views;
}

std::vector<BoardView> SelectVideoFrames(const fs::path& video, const BoardOptions& board,
                                         const FrameSelectionOptions& options,
                                         const BoardDetectionOptions& detection,
                                         int* frames_without_board) {
  STAGECAP_CHECK(options.Check());
  std::error_code ec;
  if (!fs::is_regular_file(video, ec)) {
    throw CalibrationError(fmt::format("{}: cannot open the video (no such file)", video.string()));
  }
  cv::VideoCapture cap(video.string());
  if (!cap.isOpened()) {
    throw CalibrationError(fmt::format("{}: cannot open the video", video.string()));
  }
  std::vector<BoardView> candidates;
  int missing = 0;
  cv::Mat frame;
  for (int f = 0; cap.read(frame); ++f) {
    if (f % options.step != 0) continue;
    BoardDetection det = DetectBoard(frame, board, detection);
    if (!det.found) {
      ++missing;
      continue;
    }
    const double diag = std::hypot(frame.cols, frame.rows);
    // Differs from every kept view?
    bool distinct = true;
    for (const BoardView& k : candidates) {
      double sum = 0;
      int n = 0;
      for (size_t a = 0; a < det.ids.size(); ++a) {
        for (size_t b = 0; b < k.detection.ids.size(); ++b) {
          if (k.detection.ids[b] == det.ids[a]) {
            sum += (k.detection.uv[b] - det.uv[a]).norm();
            ++n;
            break;
          }
        }
      }
      if (n > 0 && sum / n < options.min_change * diag) {
        distinct = false;
        break;
      }
    }
    if (!distinct) continue;
    BoardView v;
    v.source = fmt::format("{}#{}", video.filename().string(), f);
    v.detection = std::move(det);
    candidates.push_back(std::move(v));
  }
  if (frames_without_board != nullptr) *frames_without_board = missing;
  // Spread the kept views over the video when there are too many.
  if (static_cast<int>(candidates.size()) > options.max_views) {
    std::vector<BoardView> kept;
    for (int i = 0; i < options.max_views; ++i) {
      kept.push_back(candidates[i * candidates.size() / options.max_views]);
    }
    candidates = std::move(kept);
  }
  return candidates;
}

std::string FormatIntrinsicsReport(const IntrinsicsResult& r) {
  const Camera& c = r.camera;
  std::string s = fmt::format(
      "{}: {}x{}  fx {:.2f}  fy {:.2f}  cx {:.2f}  cy {:.2f}{}\n"
      "  distortion [{:.5f}, {:.5f}, {:.6f}, {:.6f}, {:.5f}]\n"
      "  sigma fx {:.1f} fy {:.1f} cx {:.1f} cy {:.1f} px\n"
      "  RMS {:.3f} px over {} views; coverage {:.0f} % of the image\n",
      c.name, c.width, c.height, c.fx, c.fy, c.cx, c.cy,
      c.model == CameraModel::kFisheye ? "  (fisheye)" : "", c.distortion[0], c.distortion[1],
      c.distortion[2], c.distortion[3], c.distortion[4], r.sigma_fx_fy_cx_cy[0],
      r.sigma_fx_fy_cx_cy[1], r.sigma_fx_fy_cx_cy[2], r.sigma_fx_fy_cx_cy[3], r.rms_px,
      r.used_views, 100.0 * r.coverage);
  s += "  view                              corners   rms_px\n";
  for (const ViewResidual& v : r.views) {
    s += fmt::format("  {:<34}{:>7}  {:>7.3f}{}\n", v.source, v.corners, v.rms_px,
                     v.rejected ? "  rejected (outlier)" : "");
  }
  for (const auto& [source, reason] : r.skipped) {
    s += fmt::format("  {:<34}skipped: {}\n", source, reason);
  }
  return s;
}

}  // namespace stagecap
