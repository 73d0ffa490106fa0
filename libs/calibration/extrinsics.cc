#include "calibration/extrinsics.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <numeric>
#include <sstream>
#include <unordered_map>

#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <opencv2/calib3d.hpp>

#include "core/check.h"
#include "core/logging.h"

namespace stagecap {
namespace {

double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const Eigen::Matrix3d d = a * b.transpose();
  return std::acos(std::clamp((d.trace() - 1.0) / 2.0, -1.0, 1.0)) * 180.0 / M_PI;
}

double Percentile(std::vector<double> v, double q) {
  STAGECAP_CHECK(!v.empty());
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const size_t lo = static_cast<size_t>(pos);
  const size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

Rigid3d FromCv(const cv::Mat& rvec, const cv::Mat& tvec) {
  return Rigid3d::FromRodrigues(
      Eigen::Vector3d(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)),
      Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
}

// PnP on normalized coordinates (K = I). With `ransac_threshold_norm` > 0 and
// enough points, RANSAC first; then LM refinement on the inliers.
std::optional<Rigid3d> SolvePnPNormalized(const std::vector<Eigen::Vector3d>& object,
                                          const std::vector<Eigen::Vector2d>& xn,
                                          double ransac_threshold_norm, bool planar,
                                          std::vector<int>* inliers_out = nullptr) {
  if (object.size() < 4) return std::nullopt;
  std::vector<cv::Point3d> o;
  std::vector<cv::Point2d> p;
  for (size_t i = 0; i < object.size(); ++i) {
    o.emplace_back(object[i].x(), object[i].y(), object[i].z());
    p.emplace_back(xn[i].x(), xn[i].y());
  }
  const cv::Mat k = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat rvec, tvec;
  std::vector<int> inliers;
  bool ok = false;
  if (ransac_threshold_norm > 0 && object.size() >= 8) {
    ok = cv::solvePnPRansac(o, p, k, cv::noArray(), rvec, tvec, false, 2000, ransac_threshold_norm,
                            0.999, inliers, cv::SOLVEPNP_SQPNP);
    if (ok && inliers.size() < 6) ok = false;
  } else {
    ok = cv::solvePnP(o, p, k, cv::noArray(), rvec, tvec, false,
                      planar ? cv::SOLVEPNP_IPPE : cv::SOLVEPNP_SQPNP);
    inliers.resize(object.size());
    std::iota(inliers.begin(), inliers.end(), 0);
  }
  if (!ok) return std::nullopt;
  std::vector<cv::Point3d> oi;
  std::vector<cv::Point2d> pi;
  for (int i : inliers) {
    oi.push_back(o[i]);
    pi.push_back(p[i]);
  }
  cv::solvePnPRefineLM(oi, pi, k, cv::noArray(), rvec, tvec);
  if (inliers_out != nullptr) *inliers_out = inliers;
  return FromCv(rvec, tvec);
}

double ReprojectionErrorPx(const Camera& cam, const Eigen::Vector3d& p_world,
                           const Eigen::Vector2d& uv) {
  const auto proj = cam.Project(p_world);
  if (!proj) return 1e9;
  return (*proj - uv).norm();
}

// First-order pixel error on the normalized plane.
double NormalizedErrorPx(const Camera& cam, const Rigid3d& cam_from_world,
                         const Eigen::Vector3d& p_world, const Eigen::Vector2d& xn) {
  const Eigen::Vector3d p = cam_from_world * p_world;
  if (p.z() <= 1e-9) return 1e9;
  return std::hypot(cam.fx * (p.x() / p.z() - xn.x()), cam.fy * (p.y() / p.z() - xn.y()));
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

// ===================================================================== board

bool BoardExtrinsicsOptions::Check() const {
  return min_corners >= 4 && min_shared_frames >= 1 && ba.Check();
}

BoardExtrinsicsResult ExtrinsicsFromBoard(
    const std::vector<Camera>& cameras, const std::vector<std::vector<BoardDetection>>& detections,
    const BoardOptions& board, const BoardExtrinsicsOptions& options) {
  STAGECAP_CHECK(options.Check() && board.Check());
  const int n = static_cast<int>(cameras.size());
  if (n < 2) throw CalibrationError("board extrinsics need at least 2 cameras");
  if (static_cast<int>(detections.size()) != n) {
    throw CalibrationError(
        fmt::format("board extrinsics: {} cameras but detections for {}", n, detections.size()));
  }
  const int frames = static_cast<int>(detections[0].size());
  for (int c = 0; c < n; ++c) {
    if (static_cast<int>(detections[c].size()) != frames) {
      throw CalibrationError(fmt::format("board extrinsics: {} has {} frames, {} has {}",
                                         cameras[0].name, frames, cameras[c].name,
                                         detections[c].size()));
    }
  }
  auto log = GetLogger("calibration");
  // Per view: cam_from_board.
  std::vector<std::vector<std::optional<Rigid3d>>> t(n,
                                                     std::vector<std::optional<Rigid3d>>(frames));
  std::vector<int> views(n, 0), seen_by(frames, 0);
  for (int c = 0; c < n; ++c) {
    for (int f = 0; f < frames; ++f) {
      const BoardDetection& d = detections[c][f];
      if (!d.found || static_cast<int>(d.ids.size()) < options.min_corners) continue;
      std::vector<Eigen::Vector3d> obj;
      std::vector<Eigen::Vector2d> xn;
      for (size_t k = 0; k < d.ids.size(); ++k) {
        obj.push_back(board.ObjectPoint(d.ids[k]));
        xn.push_back(cameras[c].NormalizedFromImage(d.uv[k]));
      }
      t[c][f] = SolvePnPNormalized(obj, xn, 0, true);
      if (t[c][f]) {
        ++views[c];
        ++seen_by[f];
      }
    }
  }
  for (int c = 0; c < n; ++c) {
    if (views[c] == 0) {
      throw CalibrationError(
          fmt::format("board extrinsics: {} sees the board ({}) in none of its {} frames",
                      cameras[c].name, board.Describe(), frames));
    }
  }
  int ref_frame = options.reference_frame;
  if (ref_frame < 0) {
    ref_frame =
        static_cast<int>(std::max_element(seen_by.begin(), seen_by.end()) - seen_by.begin());
  }
  if (ref_frame >= frames || seen_by[ref_frame] == 0) {
    throw CalibrationError(
        fmt::format("board extrinsics: reference frame {} has no board view", ref_frame));
  }
  int ref_cam = 0;
  while (!t[ref_cam][ref_frame]) ++ref_cam;

  // Pairwise b_from_a: the medoid of the per-frame estimates.
  std::vector<std::vector<int>> shared(n, std::vector<int>(n, 0));
  std::vector<std::vector<Rigid3d>> rel(n, std::vector<Rigid3d>(n));
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      if (a == b) continue;
      std::vector<Rigid3d> est;
      for (int f = 0; f < frames; ++f) {
        if (t[a][f] && t[b][f]) est.push_back(*t[b][f] * t[a][f]->Inverse());
      }
      shared[a][b] = static_cast<int>(est.size());
      if (est.empty()) continue;
      double best = 1e300;
      for (const Rigid3d& e : est) {
        double cost = 0;
        for (const Rigid3d& o : est) {
          cost += AngleDeg(e.RotationMatrix(), o.RotationMatrix()) +
                  100.0 * (e.translation - o.translation).norm();
        }
        if (cost < best) {
          best = cost;
          rel[a][b] = e;
        }
      }
    }
  }
  // Maximum spanning tree (Prim) from the reference camera.
  std::vector<std::optional<Rigid3d>> cam_from_ref(n);
  cam_from_ref[ref_cam] = Rigid3d();
  for (int added = 1; added < n; ++added) {
    int best_a = -1, best_b = -1, best_w = 0;
    for (int a = 0; a < n; ++a) {
      if (!cam_from_ref[a]) continue;
      for (int b = 0; b < n; ++b) {
        if (cam_from_ref[b] || shared[a][b] < options.min_shared_frames) continue;
        if (shared[a][b] > best_w) {
          best_w = shared[a][b];
          best_a = a;
          best_b = b;
        }
      }
    }
    if (best_b < 0) {
      std::string missing;
      for (int c = 0; c < n; ++c) {
        if (!cam_from_ref[c]) missing += (missing.empty() ? "" : ", ") + cameras[c].name;
      }
      throw CalibrationError(fmt::format(
          "board extrinsics: {} never see the board at the same time as the other cameras "
          "(need >= {} shared frames)",
          missing, options.min_shared_frames));
    }
    cam_from_ref[best_b] = rel[best_a][best_b] * *cam_from_ref[best_a];
    log->debug("board extrinsics: {} linked to {} over {} shared frames", cameras[best_b].name,
               cameras[best_a].name, best_w);
  }
  // World = the reference board (flipped so z points to the cameras).
  const Rigid3d board_from_refcam = t[ref_cam][ref_frame]->Inverse();
  Rigid3d world_from_refboard;
  if (options.board_is_floor && board_from_refcam.translation.z() < 0) {
    world_from_refboard =
        Rigid3d(Eigen::Vector3d(1, -1, -1).asDiagonal().toDenseMatrix(), Eigen::Vector3d::Zero());
  }
  BoardExtrinsicsResult result;
  result.cameras = cameras;
  result.reference_frame = ref_frame;
  const Rigid3d refcam_from_world = *t[ref_cam][ref_frame] * world_from_refboard.Inverse();
  for (int c = 0; c < n; ++c) {
    result.cameras[c].cam_from_world = *cam_from_ref[c] * refcam_from_world;
  }
  std::vector<Rigid3d> boards(frames);
  result.world_from_board.assign(frames, std::nullopt);
  std::vector<BoardObservation2d> obs;
  for (int f = 0; f < frames; ++f) {
    for (int c = 0; c < n; ++c) {
      if (!t[c][f]) continue;
      if (!result.world_from_board[f]) {
        boards[f] = result.cameras[c].cam_from_world.Inverse() * *t[c][f];
        result.world_from_board[f] = boards[f];
      }
      const BoardDetection& d = detections[c][f];
      for (size_t k = 0; k < d.ids.size(); ++k) {
        obs.push_back({c, f, board.ObjectPoint(d.ids[k]), d.uv[k]});
      }
    }
  }
  boards[ref_frame] = world_from_refboard;
  result.ba = BundleAdjustBoards(result.cameras, boards, obs, {}, {ref_frame}, options.ba);
  for (int f = 0; f < frames; ++f) {
    if (result.world_from_board[f]) result.world_from_board[f] = boards[f];
  }
  std::vector<double> sum2(n, 0);
  std::vector<int> count(n, 0);
  for (const BoardObservation2d& o : obs) {
    const double e =
        ReprojectionErrorPx(result.cameras[o.camera], boards[o.board] * o.corner_board, o.uv);
    sum2[o.camera] += e * e;
    ++count[o.camera];
  }
  for (int c = 0; c < n; ++c) {
    result.rms_px_per_camera.push_back(count[c] ? std::sqrt(sum2[c] / count[c]) : 0.0);
  }
  return result;
}

// ==================================================================== points

ScenePoints ReadScenePoints(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in)
    throw CalibrationError(fmt::format("{}: cannot open the scene points file", path.string()));
  ScenePoints sp;
  std::string line;
  for (int no = 1; std::getline(in, line); ++no) {
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream ss(line);
    std::string kind;
    if (!(ss >> kind)) continue;
    if (kind == "point") {
      std::string name;
      double x, y, z;
      if (!(ss >> name >> x >> y >> z)) {
        throw CalibrationError(
            fmt::format("{}:{}: expected 'point NAME X Y Z'", path.string(), no));
      }
      sp.world[name] = Eigen::Vector3d(x, y, z);
    } else if (kind == "obs") {
      std::string cam, name;
      double u, v;
      if (!(ss >> cam >> name >> u >> v)) {
        throw CalibrationError(
            fmt::format("{}:{}: expected 'obs CAMERA POINT U V'", path.string(), no));
      }
      sp.observations[cam][name] = Eigen::Vector2d(u, v);
    } else {
      throw CalibrationError(
          fmt::format("{}:{}: unknown record '{}' (point | obs)", path.string(), no, kind));
    }
  }
  for (const auto& [cam, pts] : sp.observations) {
    for (const auto& [name, uv] : pts) {
      if (!sp.world.count(name)) {
        throw CalibrationError(
            fmt::format("{}: camera {} observes point '{}' that has no 'point' "
                        "record",
                        path.string(), cam, name));
      }
    }
  }
  return sp;
}

PointsExtrinsicsResult ExtrinsicsFromPoints(const std::vector<Camera>& cameras,
                                            const ScenePoints& points) {
  PointsExtrinsicsResult result;
  result.cameras = cameras;
  for (Camera& cam : result.cameras) {
    const auto it = points.observations.find(cam.name);
    const int count = it == points.observations.end() ? 0 : static_cast<int>(it->second.size());
    if (count < 4) {
      throw CalibrationError(fmt::format(
          "points extrinsics: {} observes {} known points; PnP needs at least 4 (not all on a "
          "line)",
          cam.name, count));
    }
    std::vector<Eigen::Vector3d> obj;
    std::vector<Eigen::Vector2d> xn, uv;
    for (const auto& [name, p] : it->second) {
      obj.push_back(points.world.at(name));
      uv.push_back(p);
      xn.push_back(cam.NormalizedFromImage(p));
    }
    const auto pose = SolvePnPNormalized(obj, xn, 8.0 / cam.fx, false);
    if (!pose)
      throw CalibrationError(fmt::format("points extrinsics: PnP failed for {}", cam.name));
    cam.cam_from_world = *pose;
    double sum2 = 0;
    for (size_t i = 0; i < obj.size(); ++i) {
      const double e = ReprojectionErrorPx(cam, obj[i], uv[i]);
      sum2 += e * e;
    }
    result.rms_px_per_camera.push_back(std::sqrt(sum2 / obj.size()));
    result.points_per_camera.push_back(count);
  }
  return result;
}

// ==================================================================== person

bool PersonExtrinsicsOptions::Check() const {
  return min_confidence >= 0 && ransac_px > 0 && outlier_px > 0 && min_pair_points >= 8 &&
         top_joint_height_m >= 0 && baseline_m >= 0 && ba.Check();
}

PersonExtrinsicsResult ExtrinsicsFromPerson(const std::vector<Camera>& cameras,
                                            const PersonDetections& detections,
                                            const PersonExtrinsicsOptions& options) {
  STAGECAP_CHECK(options.Check());
  const int n = static_cast<int>(cameras.size());
  if (n < 2) throw CalibrationError("person extrinsics need at least 2 cameras");
  if (static_cast<int>(detections.per_camera.size()) != n) {
    throw CalibrationError(fmt::format("person extrinsics: {} cameras but detections for {}", n,
                                       detections.per_camera.size()));
  }
  PersonExtrinsicsResult result;
  auto say = [&](std::string s) {
    GetLogger("calibration")->info("{}", s);
    result.log.push_back(std::move(s));
  };
  const std::int64_t num_joints = static_cast<std::int64_t>(detections.joint_names.size());
  struct Obs {
    Eigen::Vector2d uv, xn;
    double confidence;
  };
  std::vector<std::unordered_map<std::int64_t, Obs>> obs(n);
  for (int c = 0; c < n; ++c) {
    for (const JointDetection2d& d : detections.per_camera[c]) {
      if (d.confidence < options.min_confidence || d.joint < 0 || d.joint >= num_joints ||
          d.frame < 0 || !d.uv.allFinite()) {
        continue;
      }
      obs[c][d.frame * num_joints + d.joint] = {d.uv, cameras[c].NormalizedFromImage(d.uv),
                                                d.confidence};
    }
  }
  double mean_f = 0;
  for (const Camera& c : cameras) mean_f += 0.5 * (c.fx + c.fy) / n;

  // ---- Pairwise essential matrices.
  struct PairPose {
    int a = -1, b = -1, inliers = 0;
    Rigid3d b_from_a;
  };
  PairPose best;
  std::vector<std::vector<int>> pair_inliers(n, std::vector<int>(n, 0));
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      std::vector<cv::Point2d> pa, pb;
      for (const auto& [key, o] : obs[a]) {
        const auto it = obs[b].find(key);
        if (it == obs[b].end()) continue;
        pa.emplace_back(o.xn.x(), o.xn.y());
        pb.emplace_back(it->second.xn.x(), it->second.xn.y());
      }
      if (static_cast<int>(pa.size()) < options.min_pair_points) continue;
      cv::Mat mask;
      cv::Mat e = cv::findEssentialMat(pa, pb, 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.9999,
                                       options.ransac_px / mean_f, mask);
      if (e.rows < 3) continue;
      cv::Mat r, tv;
      const int good =
          cv::recoverPose(e(cv::Rect(0, 0, 3, 3)), pa, pb, r, tv, 1.0, cv::Point2d(0, 0), mask);
      pair_inliers[a][b] = pair_inliers[b][a] = good;
      say(fmt::format("pair {}-{}: {} correspondences, {} essential-matrix inliers",
                      cameras[a].name, cameras[b].name, pa.size(), good));
      if (good > best.inliers) {
        Eigen::Matrix3d re;
        for (int i = 0; i < 3; ++i) {
          for (int j = 0; j < 3; ++j) re(i, j) = r.at<double>(i, j);
        }
        best = {a, b, good,
                Rigid3d(re, Eigen::Vector3d(tv.at<double>(0), tv.at<double>(1), tv.at<double>(2)))};
      }
    }
  }
  if (best.inliers < options.min_pair_points) {
    throw CalibrationError(fmt::format(
        "person extrinsics: no camera pair shares {} consistent joint detections (confidence >= "
        "{}); check that the views are synchronised and see the person",
        options.min_pair_points, options.min_confidence));
  }

  // ---- Incremental reconstruction.
  std::vector<Camera> cams = cameras;
  std::vector<bool> registered(n, false);
  cams[best.a].cam_from_world = Rigid3d();
  cams[best.b].cam_from_world = best.b_from_a;
  registered[best.a] = registered[best.b] = true;
  std::map<std::int64_t, Eigen::Vector3d> points;
  const double tri_px = 2.0 * options.ransac_px;

  auto triangulate_all = [&](double max_px) {
    points.clear();
    std::map<std::int64_t, std::vector<int>> seen;
    for (int c = 0; c < n; ++c) {
      if (!registered[c]) continue;
      for (const auto& [key, o] : obs[c]) seen[key].push_back(c);
    }
    for (auto& [key, cs] : seen) {
      while (cs.size() >= 2) {
        std::vector<Rigid3d> poses;
        std::vector<Eigen::Vector2d> xn;
        for (int c : cs) {
          poses.push_back(cams[c].cam_from_world);
          xn.push_back(obs[c].at(key).xn);
        }
        const auto p = TriangulateNormalized(poses, xn);
        if (!p) break;
        double worst = 0;
        size_t worst_i = 0;
        for (size_t i = 0; i < cs.size(); ++i) {
          const double e = NormalizedErrorPx(cams[cs[i]], poses[i], *p, xn[i]);
          if (e > worst) {
            worst = e;
            worst_i = i;
          }
        }
        if (worst <= max_px) {
          points[key] = *p;
          break;
        }
        cs.erase(cs.begin() + worst_i);
      }
    }
  };
  std::set<std::pair<int, std::int64_t>> dropped;  // (camera, key) outliers
  auto bundle_adjust = [&](double drop_px) {
    std::vector<Eigen::Vector3d> pts;
    std::vector<std::int64_t> keys;
    std::map<std::int64_t, int> index;
    for (const auto& [key, p] : points) {
      index[key] = static_cast<int>(pts.size());
      pts.push_back(p);
      keys.push_back(key);
    }
    std::vector<PointObservation2d> ba_obs;
    for (int c = 0; c < n; ++c) {
      if (!registered[c]) continue;
      for (const auto& [key, o] : obs[c]) {
        const auto it = index.find(key);
        if (it == index.end() || dropped.count({c, key})) continue;
        if (drop_px > 0 &&
            NormalizedErrorPx(cams[c], cams[c].cam_from_world, pts[it->second], o.xn) > drop_px) {
          dropped.insert({c, key});
          continue;
        }
        ba_obs.push_back({c, it->second, o.uv, 1.0});
      }
    }
    // A point seen by fewer than two cameras is not constrained: leave it out.
    std::vector<int> views(pts.size(), 0);
    for (const auto& o : ba_obs) ++views[o.point];
    ba_obs.erase(std::remove_if(ba_obs.begin(), ba_obs.end(),
                                [&](const PointObservation2d& o) { return views[o.point] < 2; }),
                 ba_obs.end());
    BundleAdjustmentOptions bo = options.ba;
    bo.scale_anchor_a = best.a;  // the first pair's baseline fixes the scale until the world frame
    bo.scale_anchor_b = best.b;
    const BundleAdjustmentSummary s = BundleAdjustPoints(cams, pts, ba_obs, {best.a}, bo);
    for (size_t i = 0; i < pts.size(); ++i) points[keys[i]] = pts[i];
    return s;
  };

  triangulate_all(tri_px);
  bundle_adjust(0);
  for (int round = 2; round < n; ++round) {
    int next = -1;
    size_t next_count = 0;
    for (int c = 0; c < n; ++c) {
      if (registered[c]) continue;
      size_t k = 0;
      for (const auto& [key, o] : obs[c]) k += points.count(key);
      if (k > next_count) {
        next_count = k;
        next = c;
      }
    }
    if (next < 0 || static_cast<int>(next_count) < options.min_pair_points) break;
    std::vector<Eigen::Vector3d> obj;
    std::vector<Eigen::Vector2d> xn;
    for (const auto& [key, o] : obs[next]) {
      const auto it = points.find(key);
      if (it == points.end()) continue;
      obj.push_back(it->second);
      xn.push_back(o.xn);
    }
    std::vector<int> inliers;
    const auto pose = SolvePnPNormalized(obj, xn, options.ransac_px / mean_f, false, &inliers);
    if (!pose) break;
    cams[next].cam_from_world = *pose;
    registered[next] = true;
    say(fmt::format("registered {} by PnP: {} of {} joints inliers", cameras[next].name,
                    inliers.size(), obj.size()));
    triangulate_all(tri_px);
    bundle_adjust(0);
  }
  std::string missing;
  for (int c = 0; c < n; ++c) {
    if (!registered[c]) missing += (missing.empty() ? "" : ", ") + cameras[c].name;
  }
  if (!missing.empty()) {
    throw CalibrationError(fmt::format(
        "person extrinsics: could not register {} (fewer than {} joints shared with the "
        "calibrated cameras)",
        missing, options.min_pair_points));
  }
  // Final: all views, outlier removal, BA again.
  triangulate_all(options.outlier_px * 2);
  bundle_adjust(0);
  bundle_adjust(options.outlier_px);
  triangulate_all(options.outlier_px);
  result.ba = bundle_adjust(options.outlier_px);
  say(
      fmt::format("bundle adjustment: {} cameras, {} joints, {} observations ({} dropped as "
                  "outliers), rms {:.2f} px, {:.2f} s",
                  result.ba.cameras, result.ba.points, result.ba.observations, dropped.size(),
                  result.ba.final_rms_px, result.ba.seconds));

  // ---- World frame: up from the body, floor from the feet.
  std::vector<int> foot, top;
  for (int j = 0; j < num_joints; ++j) {
    const std::string s = Lower(detections.joint_names[j]);
    if (s.find("ankle") != std::string::npos || s.find("toe") != std::string::npos ||
        s.find("heel") != std::string::npos) {
      foot.push_back(j);
    }
    if (s.find("head") != std::string::npos || s.find("nose") != std::string::npos ||
        s.find("neck") != std::string::npos || s.find("eye") != std::string::npos ||
        s.find("ear") != std::string::npos) {
      top.push_back(j);
    }
  }
  if (foot.empty() || top.empty()) {
    throw CalibrationError(
        "person extrinsics: the joint names give no feet (ankle/toe/heel) or head "
        "(head/nose/neck/eyes/ears): cannot set the world's up direction");
  }
  std::map<int, std::map<int, Eigen::Vector3d>> by_frame;  // frame -> joint -> point
  for (const auto& [key, p] : points) by_frame[key / num_joints][key % num_joints] = p;
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
  for (const auto& [f, js] : by_frame) {
    Eigen::Vector3d ft = Eigen::Vector3d::Zero(), hd = Eigen::Vector3d::Zero();
    int nf = 0, nh = 0;
    for (int j : foot) {
      if (js.count(j)) {
        ft += js.at(j);
        ++nf;
      }
    }
    for (int j : top) {
      if (js.count(j)) {
        hd += js.at(j);
        ++nh;
      }
    }
    if (nf && nh) up += (hd / nh - ft / nf).normalized();
  }
  if (up.norm() < 1e-9) throw CalibrationError("person extrinsics: no frame shows head and feet");
  up.normalize();
  // Body height (top joint above the lowest foot joint) per frame.
  auto stature = [&](const Eigen::Vector3d& u) {
    std::vector<double> h;
    for (const auto& [f, js] : by_frame) {
      double hi = -1e300, lo = 1e300;
      bool has_foot = false;
      for (const auto& [j, p] : js) hi = std::max(hi, u.dot(p));
      for (int j : foot) {
        if (js.count(j)) {
          lo = std::min(lo, u.dot(js.at(j)));
          has_foot = true;
        }
      }
      if (has_foot && js.size() >= 5) h.push_back(hi - lo);
    }
    return h.empty() ? 0.0 : Percentile(h, 0.95);
  };
  // Refine up by a plane through the stance feet (each foot joint its own
  // offset), when the feet cover enough floor.
  {
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    int count = 0;
    for (int j : foot) {
      std::vector<Eigen::Vector3d> pj;
      std::vector<double> hj;
      for (const auto& [f, js] : by_frame) {
        if (js.count(j)) {
          pj.push_back(js.at(j));
          hj.push_back(up.dot(js.at(j)));
        }
      }
      if (pj.size() < 10) continue;
      const double cut = Percentile(hj, 0.3);
      std::vector<Eigen::Vector3d> low;
      for (size_t i = 0; i < pj.size(); ++i) {
        if (hj[i] <= cut) low.push_back(pj[i]);
      }
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& p : low) mean += p / static_cast<double>(low.size());
      for (const auto& p : low) scatter += (p - mean) * (p - mean).transpose();
      count += static_cast<int>(low.size());
    }
    const double h = stature(up);
    if (count >= 20 && h > 0) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(scatter / count);
      const Eigen::Vector3d normal = es.eigenvectors().col(0);
      const double spread = std::sqrt(std::max(0.0, es.eigenvalues()(1)));
      const double angle = std::acos(std::min(1.0, std::abs(normal.dot(up)))) * 180.0 / M_PI;
      if (spread > 0.05 * h && angle < 20.0) {
        say(fmt::format("up: floor plane through the stance feet ({:.1f} deg from the body axis)",
                        angle));
        up = normal.dot(up) > 0 ? normal : -normal;
      } else {
        say("up: body axis (the feet cover too little floor for a plane)");
      }
    }
  }
  const double height = stature(up);
  double scale = 1.0;
  if (options.top_joint_height_m > 0) {
    if (height <= 0) throw CalibrationError("person extrinsics: cannot measure the body height");
    scale = options.top_joint_height_m / height;
    result.scale_source = fmt::format("top joint height {:.3f} m", options.top_joint_height_m);
  } else if (options.baseline_m > 0) {
    const int a = options.baseline_camera_a, b = options.baseline_camera_b;
    if (a < 0 || b < 0 || a >= n || b >= n || a == b) {
      throw CalibrationError("person extrinsics: the baseline names two different cameras");
    }
    scale = options.baseline_m / (cams[a].CenterWorld() - cams[b].CenterWorld()).norm();
    result.scale_source = fmt::format("baseline {}-{} = {:.3f} m", cameras[a].name, cameras[b].name,
                                      options.baseline_m);
  } else {
    result.scale_source = "none (arbitrary units: give a height or a baseline)";
  }
  std::vector<double> foot_h;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& [key, p] : points) {
    mean += p / static_cast<double>(points.size());
    if (std::find(foot.begin(), foot.end(), static_cast<int>(key % num_joints)) != foot.end()) {
      foot_h.push_back(up.dot(p));
    }
  }
  const double floor_level = Percentile(foot_h, 0.05);
  const Eigen::Vector3d origin = mean - (up.dot(mean) - floor_level) * up;
  Eigen::Vector3d x = cams[0].CenterWorld() - origin;
  x -= up.dot(x) * up;
  if (x.norm() < 1e-9) x = up.unitOrthogonal();
  x.normalize();
  Similarity3d world_from_rec;
  world_from_rec.scale = scale;
  world_from_rec.rotation.row(0) = x.transpose();
  world_from_rec.rotation.row(1) = up.cross(x).transpose();
  world_from_rec.rotation.row(2) = up.transpose();
  world_from_rec.translation = -scale * (world_from_rec.rotation * origin);
  TransformCameras(world_from_rec, cams);
  say(
      fmt::format("world: z up, floor at the lowest foot joints, scale {}; body height (top "
                  "joint over feet) {:.3f} m",
                  result.scale_source, height * scale));

  result.cameras = cams;
  std::vector<double> sum2(n, 0);
  result.observations_per_camera.assign(n, 0);
  for (const auto& [key, p] : points) {
    const Eigen::Vector3d pw = world_from_rec * p;
    result.points_world.push_back(pw);
    result.point_keys.emplace_back(static_cast<int>(key / num_joints),
                                   static_cast<int>(key % num_joints));
    for (int c = 0; c < n; ++c) {
      const auto it = obs[c].find(key);
      if (it == obs[c].end() || dropped.count({c, key})) continue;
      const double e = ReprojectionErrorPx(cams[c], pw, it->second.uv);
      sum2[c] += e * e;
      ++result.observations_per_camera[c];
    }
  }
  for (int c = 0; c < n; ++c) {
    const int k = result.observations_per_camera[c];
    result.rms_px_per_camera.push_back(k ? std::sqrt(sum2[c] / k) : 0.0);
  }
  return result;
}

}  // namespace stagecap
