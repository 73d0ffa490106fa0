#include "eval/pose_eval.h"

#include <cmath>
#include <filesystem>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/joints.h"

namespace stagecap {
namespace {

// Every canonical joint at a fixed place per frame (metres).
PoseFrame Truth(int frame) {
  PoseFrame p;
  p.frame = frame;
  int k = 0;
  for (auto name : kCanonicalJointNames) {
    p.joints[std::string(name)] = Eigen::Vector3d(0.1 * k, 0.05 * frame, 1.0);
    ++k;
  }
  return p;
}

TEST_CASE("Stats: mean, std, PCK and AUC of known errors") {
  const JointStats s = Stats({0.0, 10.0, 20.0, 30.0}, 1);
  CHECK(s.count == 4);
  CHECK(s.missing == 1);
  CHECK(s.mean_cm == Approx(15.0));
  CHECK(s.std_cm == Approx(std::sqrt(125.0)));  // population std
  REQUIRE(s.pck.size() == 101);
  CHECK(s.pck[0] == Approx(0.25));  // only the 0 cm error
  CHECK(s.pck[10] == Approx(0.5));  // <= 10 cm
  CHECK(s.pck[29] == Approx(0.75));
  CHECK(s.pck[100] == Approx(1.0));
  // AUC: the trapezoid of the step curve over 0..100 cm, normalised.
  double auc = 0;
  for (int t = 0; t < 100; ++t) auc += 0.5 * (s.pck[t] + s.pck[t + 1]) / 100;
  CHECK(s.auc == Approx(auc));
  CHECK(s.auc == Approx(0.85).margin(0.01));  // 1 - mean/100 for errors within 0..100
  const JointStats none = Stats({}, 0);
  CHECK(none.count == 0);
  CHECK(none.pck.empty());
}

// The left wrist off by 20 cm in frames 3..9 and missing in frame 12, the
// right ankle off by 16 cm in frames 20..21, everything else exact.
TEST_CASE("Evaluate: errors, misses at 100 cm and the longest run off per joint and overall") {
  std::vector<PoseFrame> gt, poses;
  for (int f = 0; f < 30; ++f) {
    gt.push_back(Truth(f));
    PoseFrame p = Truth(f);
    if (f >= 3 && f <= 9) p.joints["l_wrist"] += Eigen::Vector3d(0.2, 0, 0);
    if (f == 12) p.joints.erase("l_wrist");
    if (f == 20 || f == 21) p.joints["r_ankle"] += Eigen::Vector3d(0, 0.16, 0);
    if (f != 25) poses.push_back(p);  // frame 25 missing whole
  }
  const EvalTable t = Evaluate(gt, poses);
  REQUIRE(t.size() == 6);
  auto row = [&](const char* name) {
    for (const auto& [n, s] : t)
      if (n == name) return s;
    FAIL("no row " << name);
    return JointStats{};
  };
  const JointStats lw = row("LW");
  CHECK(lw.count == 30);
  CHECK(lw.missing == 2);  // frame 12 and frame 25
  CHECK(lw.mean_cm == Approx((7 * 20.0 + 2 * 100.0) / 30));
  CHECK(lw.longest_off_frames == 7);  // frames 3..9
  CHECK(row("RA").longest_off_frames == 2);
  CHECK(row("RA").missing == 1);
  CHECK(row("RW").longest_off_frames == 1);  // only the missing frame 25
  CHECK(row("N").mean_cm == Approx(100.0 / 30));
  const JointStats all = row("ALL");
  CHECK(all.count == 30 * kNumCanonicalJoints);
  CHECK(all.missing == kNumCanonicalJoints + 1);
  CHECK(all.longest_off_frames == 7);
  // A higher threshold no longer counts the right ankle's 16 cm.
  EvalOptions lax;
  lax.off_threshold_cm = 17;
  const EvalTable t2 = Evaluate(gt, poses, lax);
  CHECK(t2[3].first == "RA");
  CHECK(t2[3].second.longest_off_frames == 1);  // frame 25 only
}

TEST_CASE("EvalReport: SPEC's fields plus misses, longest runs and motion") {
  std::vector<PoseFrame> gt;
  for (int f = 0; f < 10; ++f) gt.push_back(Truth(f));
  const EvalTable t = Evaluate(gt, gt);
  const nlohmann::json r = EvalReport("full", 10, t, Motion(gt, gt));
  CHECK(r["method"] == "full");
  CHECK(r["frames"] == 10);
  CHECK(r["off_threshold_cm"] == 15.0);
  for (const char* j : {"LW", "RW", "LA", "RA", "N", "ALL"}) {
    INFO(j);
    REQUIRE(r["joints"].contains(j));
    CHECK(r["joints"][j]["mean_cm"] == 0.0);
    CHECK(r["joints"][j]["auc"] == Approx(1.0));
    CHECK(r["joints"][j]["longest_off_frames"] == 0);
    CHECK(r["joints"][j]["missing"] == 0);
  }
  // Constant velocity: no jitter, no lag against itself.
  CHECK(r["motion"]["jitter_mm_per_frame2"].get<double>() == Approx(0.0).margin(1e-9));
}

TEST_CASE("CompareWithReference: median distance per joint over the common frames") {
  std::vector<PoseFrame> ref, a;
  for (int f = 0; f < 9; ++f) {
    ref.push_back(Truth(f));
    PoseFrame p = Truth(f);
    for (auto& [name, x] : p.joints) x.z() += 0.01 * (f % 3);  // 0, 1, 2 cm
    if (f != 4) a.push_back(p);
  }
  const ReferenceComparison c = CompareWithReference(ref, {a});
  REQUIRE(c.joints.size() == static_cast<size_t>(kNumCanonicalJoints));
  CHECK(c.joints[0].frames[0] == 8);
  CHECK(c.joints[0].median_cm[0] == Approx(1.0));
  REQUIRE(c.all_median_cm.size() == 1);
  CHECK(c.all_median_cm[0] == Approx(1.0));
}

TEST_CASE("PlotPck writes a PNG and names the file it cannot write") {
  std::vector<PoseFrame> gt;
  for (int f = 0; f < 5; ++f) gt.push_back(Truth(f));
  const std::vector<std::pair<std::string, EvalTable>> methods = {{"a", Evaluate(gt, gt)}};
  const std::filesystem::path png = std::filesystem::temp_directory_path() / "stagecap_pck.png";
  PlotPck(methods, png.string());
  CHECK(std::filesystem::file_size(png) > 1000);
  std::filesystem::remove(png);
  CHECK_THROWS_WITH(PlotPck(methods, "/nonexistent/dir/x.png"),
                    Catch::Contains("/nonexistent/dir/x.png"));
}

}  // namespace
}  // namespace stagecap
