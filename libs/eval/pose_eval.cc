#include "eval/pose_eval.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/joints.h"
#include "io/pose_motion.h"

namespace stagecap {

JointStats Stats(const std::vector<double>& errors_cm, int missing) {
  JointStats s;
  s.count = static_cast<int>(errors_cm.size());
  s.missing = missing;
  if (errors_cm.empty()) return s;
  double sum = 0, sum2 = 0;
  for (double e : errors_cm) {
    sum += e;
    sum2 += e * e;
  }
  s.mean_cm = sum / s.count;
  s.std_cm = std::sqrt(std::max(0.0, sum2 / s.count - s.mean_cm * s.mean_cm));
  s.pck.assign(101, 0);
  for (int t = 0; t <= 100; ++t) {
    int n = 0;
    for (double e : errors_cm) n += e <= t;
    s.pck[t] = static_cast<double>(n) / s.count;
  }
  double auc = 0;
  for (int t = 0; t < 100; ++t) auc += 0.5 * (s.pck[t] + s.pck[t + 1]) / 100;
  s.auc = auc;
  return s;
}

namespace {

// The longest run of true values.
int LongestRun(const std::vector<bool>& off) {
  int best = 0, run = 0;
  for (bool o : off) {
    run = o ? run + 1 : 0;
    best = std::max(best, run);
  }
  return best;
}

}  // namespace

EvalTable Evaluate(const std::vector<PoseFrame>& gt, const std::vector<PoseFrame>& poses,
                   const EvalOptions& options) {
  std::map<std::int64_t, const PoseFrame*> by_frame;
  for (const PoseFrame& p : poses) by_frame[p.frame] = &p;
  // The errors (cm; 100 for a miss) of `names` over the ground truth's
  // frames, and per frame whether any of them was off.
  auto errors_of = [&](const std::vector<std::string>& names, int* missing,
                       std::vector<bool>* off) {
    std::vector<double> e;
    *missing = 0;
    off->clear();
    for (const PoseFrame& g : gt) {
      const auto it = by_frame.find(g.frame);
      bool frame_off = false;
      for (const std::string& n : names) {
        const auto gj = g.joints.find(n);
        if (gj == g.joints.end()) continue;
        const PoseFrame* p = it == by_frame.end() ? nullptr : it->second;
        const auto pj = p ? p->joints.find(n) : g.joints.end();
        double err = 100.0;
        if (!p || pj == p->joints.end()) {
          ++*missing;
        } else {
          err = 100.0 * (pj->second - gj->second).norm();
        }
        e.push_back(err);
        frame_off = frame_off || err > options.off_threshold_cm;
      }
      off->push_back(frame_off);
    }
    return e;
  };
  EvalTable out;
  std::vector<bool> off;
  for (const EvalJoint& j : kEvalJoints) {
    int missing = 0;
    const auto e = errors_of({std::string(JointName(j.joint))}, &missing, &off);
    JointStats s = Stats(e, missing);
    s.longest_off_frames = LongestRun(off);
    out.emplace_back(std::string(j.short_name), s);
  }
  std::vector<std::string> all;
  for (auto n : kCanonicalJointNames) all.emplace_back(n);
  int missing = 0;
  const auto e = errors_of(all, &missing, &off);
  JointStats s = Stats(e, missing);
  s.longest_off_frames = LongestRun(off);
  out.emplace_back("ALL", s);
  return out;
}

double MeanJitter(const std::vector<PoseFrame>& poses) {
  double sum = 0;
  int n = 0;
  for (auto name : kCanonicalJointNames) {
    if (const auto a = MeanAccelerationMm(poses, std::string(name))) {
      sum += *a;
      ++n;
    }
  }
  return n ? sum / n : MotionStats::kNaN;
}

MotionStats Motion(const std::vector<PoseFrame>& poses, const std::vector<PoseFrame>& reference) {
  MotionStats m;
  m.jitter_mm = MeanJitter(poses);
  m.reference_jitter_mm = MeanJitter(reference);
  m.lag_l_wrist = LagFrames(poses, reference, "l_wrist").value_or(MotionStats::kNaN);
  m.lag_r_wrist = LagFrames(poses, reference, "r_wrist").value_or(MotionStats::kNaN);
  return m;
}

ReferenceComparison CompareWithReference(const std::vector<PoseFrame>& ref,
                                         const std::vector<std::vector<PoseFrame>>& poses) {
  auto index = [](const std::vector<PoseFrame>& v) {
    std::map<std::int64_t, const PoseFrame*> m;
    for (const PoseFrame& p : v) m[p.frame] = &p;
    return m;
  };
  auto jitter = [](const std::vector<PoseFrame>& v, const std::string& j) {
    return MeanAccelerationMm(v, j).value_or(MotionStats::kNaN);
  };
  auto median = [](std::vector<double> d) {
    if (d.empty()) return MotionStats::kNaN;
    std::sort(d.begin(), d.end());
    return d[d.size() / 2];
  };
  const auto ref_index = index(ref);
  std::vector<std::map<std::int64_t, const PoseFrame*>> idx;
  for (const auto& p : poses) idx.push_back(index(p));
  ReferenceComparison out;
  std::vector<std::vector<double>> all(poses.size());
  for (auto name : kCanonicalJointNames) {
    const std::string j(name);
    bool any = false;
    for (const auto& [f, p] : ref_index) any = any || p->joints.count(j);
    if (!any) continue;
    ReferenceJoint rj;
    rj.joint = j;
    rj.reference_jitter_mm = jitter(ref, j);
    for (size_t m = 0; m < poses.size(); ++m) {
      std::vector<double> d;
      for (const auto& [f, p] : ref_index) {
        const auto it = idx[m].find(f);
        if (it == idx[m].end()) continue;
        const auto a = p->joints.find(j), b = it->second->joints.find(j);
        if (a == p->joints.end() || b == it->second->joints.end()) continue;
        d.push_back(100 * (a->second - b->second).norm());
      }
      all[m].insert(all[m].end(), d.begin(), d.end());
      rj.frames.push_back(static_cast<int>(d.size()));
      rj.median_cm.push_back(median(d));
      rj.jitter_mm.push_back(jitter(poses[m], j));
    }
    out.joints.push_back(rj);
  }
  for (auto& d : all) out.all_median_cm.push_back(median(d));
  return out;
}

nlohmann::json EvalReport(const std::string& method, int frames, const EvalTable& table,
                          const MotionStats& motion, const EvalOptions& options) {
  nlohmann::json report;
  report["method"] = method;
  report["frames"] = frames;
  report["off_threshold_cm"] = options.off_threshold_cm;
  for (const auto& [name, s] : table) {
    report["joints"][name] = {{"mean_cm", s.mean_cm},
                              {"std_cm", s.std_cm},
                              {"auc", s.auc},
                              {"missing", s.missing},
                              {"longest_off_frames", s.longest_off_frames}};
  }
  auto number = [](double v) { return std::isnan(v) ? nlohmann::json() : nlohmann::json(v); };
  report["motion"] = {
      {"jitter_mm_per_frame2", number(motion.jitter_mm)},
      {"gt_jitter_mm_per_frame2", number(motion.reference_jitter_mm)},
      {"lag_frames",
       {{"l_wrist", number(motion.lag_l_wrist)}, {"r_wrist", number(motion.lag_r_wrist)}}}};
  return report;
}

void PlotPck(const std::vector<std::pair<std::string, EvalTable>>& methods,
             const std::string& path) {
  const int W = 900, H = 520, x0 = 60, y0 = 30, pw = 560, ph = 420;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::rectangle(img, {x0, y0}, {x0 + pw, y0 + ph}, {0, 0, 0});
  for (int t = 0; t <= 100; t += 20) {
    const int x = x0 + t * pw / 100;
    cv::line(img, {x, y0 + ph}, {x, y0 + ph + 5}, {0, 0, 0});
    cv::putText(img, std::to_string(t), {x - 10, y0 + ph + 20}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                {0, 0, 0});
  }
  cv::putText(img, "threshold (cm)", {x0 + pw / 2 - 50, y0 + ph + 40}, cv::FONT_HERSHEY_SIMPLEX,
              0.5, {0, 0, 0});
  cv::putText(img, "PCK (ALL joints)", {x0, y0 - 10}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0});
  const cv::Scalar colors[] = {{200, 60, 30},  {30, 140, 30}, {30, 30, 200},
                               {160, 30, 160}, {0, 140, 200}, {90, 90, 90}};
  for (size_t m = 0; m < methods.size(); ++m) {
    const JointStats& s = methods[m].second.back().second;
    if (s.pck.empty()) continue;
    const cv::Scalar col = colors[m % 6];
    for (int t = 0; t < 100; ++t) {
      cv::line(img, {x0 + t * pw / 100, y0 + ph - static_cast<int>(s.pck[t] * ph)},
               {x0 + (t + 1) * pw / 100, y0 + ph - static_cast<int>(s.pck[t + 1] * ph)}, col, 2);
    }
    cv::putText(img, fmt::format("{} (AUC {:.3f})", methods[m].first, s.auc),
                {x0 + pw + 15, y0 + 20 + 25 * static_cast<int>(m)}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                col, 1);
  }
  if (!cv::imwrite(path, img)) throw std::runtime_error(path + ": cannot write");
}

}  // namespace stagecap
