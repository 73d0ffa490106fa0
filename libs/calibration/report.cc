#include "calibration/report.h"

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>
#include <opencv2/imgproc.hpp>

#include "core/check.h"
#include "core/triangulation.h"

namespace stagecap {
namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

}  // namespace

bool ReprojectionReportOptions::Check() const { return inlier_px > 0; }

CalibrationReport ComputeReprojectionReport(
    const std::vector<Camera>& cameras,
    const std::vector<std::vector<KeyedObservation>>& observations,
    const ReprojectionReportOptions& options) {
  STAGECAP_CHECK(options.Check() && observations.size() == cameras.size());
  const int n = static_cast<int>(cameras.size());
  std::map<std::int64_t, std::vector<std::pair<int, Eigen::Vector2d>>> by_point;
  for (int c = 0; c < n; ++c) {
    for (const KeyedObservation& o : observations[c]) by_point[o.point].emplace_back(c, o.uv);
  }
  CalibrationReport report;
  report.residuals.resize(n);
  std::vector<std::vector<double>> errors(n);
  std::vector<int> outliers(n, 0);
  std::vector<double> all;
  for (const auto& [key, views] : by_point) {
    if (views.size() < 2) continue;
    std::vector<std::pair<int, Eigen::Vector2d>> used = views;
    std::optional<Eigen::Vector3d> p;
    while (used.size() >= 2) {
      std::vector<PointObservation> po;
      for (const auto& [c, uv] : used) po.push_back({&cameras[c], uv, 1.0});
      p = TriangulateDlt(po);
      if (!p) break;
      double worst = 0;
      size_t wi = 0;
      for (size_t i = 0; i < used.size(); ++i) {
        const auto q = cameras[used[i].first].Project(*p);
        const double e = q ? (*q - used[i].second).norm() : 1e9;
        if (e > worst) {
          worst = e;
          wi = i;
        }
      }
      if (worst <= options.inlier_px) break;
      used.erase(used.begin() + wi);
      p.reset();
    }
    if (!p) continue;
    ++report.points;
    report.points_world.push_back(*p);
    for (const auto& [c, uv] : views) {
      const auto q = cameras[c].Project(*p);
      if (!q) continue;
      const double e = (*q - uv).norm();
      if (e > options.inlier_px) {
        ++outliers[c];
        continue;
      }
      errors[c].push_back(e);
      all.push_back(e);
      report.residuals[c].emplace_back(uv, *q);
    }
  }
  for (int c = 0; c < n; ++c) {
    CameraReprojectionStats s;
    s.name = cameras[c].name;
    s.count = static_cast<int>(errors[c].size()) + outliers[c];
    s.outliers = outliers[c];
    double sum2 = 0;
    for (double e : errors[c]) sum2 += e * e;
    s.rms_px = errors[c].empty() ? 0 : std::sqrt(sum2 / errors[c].size());
    s.median_px = Quantile(errors[c], 0.5);
    s.p90_px = Quantile(errors[c], 0.9);
    report.cameras.push_back(s);
  }
  report.median_px = Quantile(all, 0.5);
  return report;
}

std::string FormatReprojectionReport(const CalibrationReport& r) {
  std::string s = fmt::format("reprojection of {} triangulated points\n", r.points);
  s += "camera        observations  outliers   rms_px  median_px  p90_px\n";
  for (const auto& c : r.cameras) {
    s += fmt::format("{:<14}{:>12}{:>10}{:>9.2f}{:>11.2f}{:>8.2f}\n", c.name, c.count, c.outliers,
                     c.rms_px, c.median_px, c.p90_px);
  }
  s += fmt::format("overall median {:.2f} px\n", r.median_px);
  return s;
}

cv::Mat DrawCalibrationLayout(const std::vector<Camera>& cameras, const CalibrationReport& report,
                              double magnify) {
  const int panel = 560, thumb_w = 280;
  const int n = static_cast<int>(cameras.size());
  const int per_row = std::max(1, 2 * panel / thumb_w);
  // Thumbnails keep the image aspect ratio.
  int thumb_h = 0;
  for (const Camera& c : cameras) {
    thumb_h = std::max(thumb_h, c.width > 0 ? thumb_w * c.height / c.width : thumb_w);
  }
  const int rows = (n + per_row - 1) / per_row;
  cv::Mat img(panel + 30 + rows * (thumb_h + 30), 2 * panel, CV_8UC3, cv::Scalar(255, 255, 255));
  // Bounds over cameras and points.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  auto grow = [&](const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (const Camera& c : cameras) grow(c.CenterWorld());
  for (const auto& p : report.points_world) grow(p);
  grow(Eigen::Vector3d::Zero());
  const double extent = std::max(1e-6, (hi - lo).maxCoeff()) * 1.15;
  const Eigen::Vector3d mid = 0.5 * (lo + hi);
  const double k = (panel - 40) / extent;
  const cv::Scalar black(0, 0, 0), grey(170, 170, 170), blue(200, 90, 20), red(30, 30, 220),
      green(40, 160, 40);
  // Views: (axis a horizontal, axis b vertical up).
  const int axes[2][2] = {{0, 1}, {0, 2}};
  const char* titles[2] = {"top view (x right, y up)", "side view (x right, z up)"};
  for (int v = 0; v < 2; ++v) {
    const int ox = v * panel;
    const int a = axes[v][0], b = axes[v][1];
    auto to_px = [&](const Eigen::Vector3d& p) {
      return cv::Point(static_cast<int>(ox + panel / 2 + (p(a) - mid(a)) * k),
                       static_cast<int>(30 + panel / 2 - (p(b) - mid(b)) * k));
    };
    cv::rectangle(img, cv::Rect(ox + 2, 2, panel - 4, panel + 26), grey, 1);
    cv::putText(img, titles[v], cv::Point(ox + 10, 22), cv::FONT_HERSHEY_SIMPLEX, 0.55, black, 1,
                cv::LINE_AA);
    const size_t stride = std::max<size_t>(1, report.points_world.size() / 4000);
    for (size_t i = 0; i < report.points_world.size(); i += stride) {
      cv::circle(img, to_px(report.points_world[i]), 1, grey, -1);
    }
    // Origin and a 1 m axis.
    const Eigen::Vector3d o = Eigen::Vector3d::Zero();
    Eigen::Vector3d ea = Eigen::Vector3d::Zero(), eb = Eigen::Vector3d::Zero();
    ea(a) = 1;
    eb(b) = 1;
    cv::arrowedLine(img, to_px(o), to_px(ea), red, 2, cv::LINE_AA, 0, 0.08);
    cv::arrowedLine(img, to_px(o), to_px(eb), green, 2, cv::LINE_AA, 0, 0.08);
    cv::putText(img, "1 m", to_px(ea) + cv::Point(4, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, red, 1);
    for (const Camera& c : cameras) {
      const Eigen::Vector3d centre = c.CenterWorld();
      const Eigen::Vector3d axis =
          c.cam_from_world.RotationMatrix().transpose() * Eigen::Vector3d::UnitZ();
      cv::circle(img, to_px(centre), 5, blue, -1, cv::LINE_AA);
      cv::arrowedLine(img, to_px(centre), to_px(centre + 0.08 * extent * axis), blue, 2,
                      cv::LINE_AA, 0, 0.25);
      // Labels near the right edge go to the left of the camera.
      const cv::Point at = to_px(centre);
      const cv::Point offset = at.x > ox + panel - 80 ? cv::Point(-75, -9) : cv::Point(7, -7);
      cv::putText(img, c.name, at + offset, cv::FONT_HERSHEY_SIMPLEX, 0.45, black, 1, cv::LINE_AA);
    }
  }
  if (magnify <= 0) {
    const double s0 =
        cameras.empty() || cameras[0].width <= 0 ? 1.0 : double(thumb_w - 8) / cameras[0].width;
    magnify = std::clamp(6.0 / std::max(report.median_px * s0, 1e-9), 1.0, 50.0);
    magnify = std::round(magnify);
  }
  for (int c = 0; c < n; ++c) {
    const int x0 = (c % per_row) * thumb_w, y0 = panel + 30 + (c / per_row) * (thumb_h + 30);
    const Camera& cam = cameras[c];
    const double s = cam.width > 0 ? double(thumb_w - 8) / cam.width : 1.0;
    cv::rectangle(img,
                  cv::Rect(x0 + 4, y0 + 20, static_cast<int>(cam.width * s),
                           static_cast<int>(cam.height * s)),
                  black, 1);
    std::string label = cam.name;
    if (c < static_cast<int>(report.cameras.size())) {
      label += fmt::format("  rms {:.2f} px  (errors x{:.0f})", report.cameras[c].rms_px, magnify);
    }
    cv::putText(img, label, cv::Point(x0 + 4, y0 + 14), cv::FONT_HERSHEY_SIMPLEX, 0.4, black, 1,
                cv::LINE_AA);
    if (c >= static_cast<int>(report.residuals.size())) continue;
    const auto& res = report.residuals[c];
    const size_t stride = std::max<size_t>(1, res.size() / 1500);
    for (size_t i = 0; i < res.size(); i += stride) {
      const auto& [obs, rep] = res[i];
      const cv::Point p(static_cast<int>(x0 + 4 + obs.x() * s),
                        static_cast<int>(y0 + 20 + obs.y() * s));
      const Eigen::Vector2d d = (rep - obs) * magnify * s;
      cv::line(img, p, p + cv::Point(static_cast<int>(d.x()), static_cast<int>(d.y())), red, 1);
      cv::circle(img, p, 1, green, -1);
    }
  }
  return img;
}

}  // namespace stagecap
