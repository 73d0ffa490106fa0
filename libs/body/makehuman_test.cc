#include "body/makehuman.h"

#include <fstream>
#include <set>

#include <catch2/catch.hpp>
#include <opencv2/imgproc.hpp>

#include "core/camera_ring.h"
#include "support/shared_data.h"

namespace stagecap {
namespace {

const MakeHumanImport* Import() {
  static const std::optional<MakeHumanImport> import = []() -> std::optional<MakeHumanImport> {
    const auto dir = testing::SharedDataPath("actor/makehuman");
    if (!dir) return std::nullopt;
    return ImportMakeHuman(*dir);
  }();
  return import ? &*import : nullptr;
}

#define REQUIRE_MAKEHUMAN()                                                                 \
  if (Import() == nullptr) {                                                                \
    std::cout << "SKIPPED: ../shared/data/actor/makehuman is absent (developer/CI data)\n"; \
    return;                                                                                 \
  }

TEST_CASE("MakeHuman import: body, clothes, skeleton at the joint centres") {
  REQUIRE_MAKEHUMAN();
  const Actor& a = Import()->actor;
  std::set<int> labels(a.mesh.face_label.begin(), a.mesh.face_label.end());
  CHECK(labels == std::set<int>{kLabelSkin, kLabelHair, kLabelShirt, kLabelTrousers, kLabelShoes});
  const SkeletonState rest = a.skeleton.ForwardKinematics(a.skeleton.RestPose());
  const auto p = [&](const char* n) { return rest.world_p[a.skeleton.JointIndex(n)]; };
  CHECK(p("head_top").z() == Approx(1.69).margin(0.05));
  CHECK(p("l_wrist").x() < -0.3);            // actor's left at -x
  CHECK(p("l_toe").y() > p("l_ankle").y());  // faces +y
  CHECK(p("l_ankle").z() > 0.03);
  CHECK(a.mesh.vertices.row(2).minCoeff() == Approx(0.0).margin(0.01));  // soles on the floor
}

TEST_CASE("MakeHuman: bone-heat weights agree with MakeHuman's own for >= 90% of body vertices") {
  REQUIRE_MAKEHUMAN();
  const MakeHumanImport& m = *Import();
  int agree = 0, total = 0;
  std::map<std::string, std::pair<int, int>> per_joint;
  for (int v = 0; v < m.actor.mesh.num_vertices(); ++v) {
    const int b = m.base_vertex[v];
    if (b < 0 || m.reference_dominant_joint[b] < 0) continue;
    const int ref = m.reference_dominant_joint[b];
    const bool ok = m.actor.weights.Dominant(v) == ref;
    ++total;
    agree += ok;
    auto& pj = per_joint[m.actor.skeleton.joint(ref).name];
    pj.first += ok;
    pj.second += 1;
  }
  for (const auto& [name, c] : per_joint) UNSCOPED_INFO(name << ": " << c.first << "/" << c.second);
  const double rate = static_cast<double>(agree) / total;
  INFO("dominant bone agreement " << rate << " over " << total << " body vertices");
  CHECK(total > 5000);
  CHECK(rate >= 0.90);
}

TEST_CASE("MakeHuman without clothes: weights agree on the whole body") {
  const auto dir = STAGECAP_REQUIRE_SHARED_DATA("actor/makehuman");
  if (dir.empty()) return;
  MakeHumanOptions o;
  o.assets = {};
  const MakeHumanImport m = ImportMakeHuman(dir, o);
  int agree = 0, total = 0;
  for (int v = 0; v < m.actor.mesh.num_vertices(); ++v) {
    const int b = m.base_vertex[v];
    if (b < 0 || m.reference_dominant_joint[b] < 0) continue;
    ++total;
    agree += m.actor.weights.Dominant(v) == m.reference_dominant_joint[b];
  }
  INFO("dominant bone agreement " << static_cast<double>(agree) / total << " over " << total
                                  << " vertices");
  CHECK(total > 12000);
  CHECK(static_cast<double>(agree) / total >= 0.90);
}

TEST_CASE("MakeHuman: SoG inside the body, covering the silhouette") {
  REQUIRE_MAKEHUMAN();
  const Actor& a = Import()->actor;
  INFO(a.sog.size() << " Gaussians");
  CHECK(a.sog.size() >= 40);
  CHECK(a.sog.size() <= 80);
  const SkeletonState rest = a.skeleton.ForwardKinematics(a.skeleton.RestPose());
  std::vector<Eigen::Vector3d> c;
  a.sog.Centers(rest, &c);
  int outside = 0;
  int outside_skin = 0;
  for (const auto& x : c) {
    const bool in_skin = IsInsideMesh(Import()->body_surface, x);
    outside_skin += in_skin ? 0 : 1;
    outside += in_skin || IsInsideMesh(a.mesh, x) ? 0 : 1;
  }
  INFO(outside_skin << " centres outside the skin, " << outside << " outside skin and clothes");
  CHECK(outside == 0);
  CameraRingOptions ring;
  ring.num_cameras = 3;
  const Skeleton& sk = a.skeleton;
  auto set = [&](Eigen::VectorXd q, const char* joint, int k, double v) {
    q(sk.joint(sk.JointIndex(joint)).dofs[k]) = v;
    return q;
  };
  std::vector<Eigen::VectorXd> poses = {sk.RestPose()};
  poses.push_back(
      set(set(sk.RestPose(), "l_shoulder", 0, 0.6), "r_shoulder", 0, -0.6));  // arms raised
  poses.push_back(set(set(set(poses[1], "l_hip", 0, 0.6), "l_knee", 0, 0.9), "pelvis", 3,
                      0.7));  // a step, turned
  const SogCoverage m = MeasureSogCoverage(a, poses, MakeCameraRing(ring));
  const double worst_cover = m.worst_coverage, worst_spill = m.worst_spill;
  INFO("worst coverage " << worst_cover << ", spill " << worst_spill);
  CHECK(worst_cover >= 0.90);
  CHECK(worst_spill <= 0.10);
}

TEST_CASE("MakeHuman: a .mhclo pointing at missing vertices is rejected") {
  const auto src = STAGECAP_REQUIRE_SHARED_DATA("actor/makehuman");
  if (src.empty()) return;
  const auto dir = testing::MakeTempDir("makehuman_bad");
  for (const char* f : {"base.obj", "default.mhskel"}) std::filesystem::copy_file(src / f, dir / f);
  std::filesystem::create_directories(dir / "assets/clothes/broken");
  std::ofstream(dir / "assets/clothes/broken/broken.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
  std::ofstream(dir / "assets/clothes/broken/broken.mhclo")
      << "name broken\nobj_file broken.obj\nx_scale 1 2 1.0\ny_scale 1 2 1.0\nz_scale 1 2 "
         "1.0\nverts 0\n"
      << "1 2 3 0.3 0.3 0.4 0 0 0\n1 2 99999 0.3 0.3 0.4 0 0 0\n3\n";
  MakeHumanOptions o;
  o.assets = {"clothes/broken"};
  CHECK_THROWS_WITH(ImportMakeHuman(dir, o),
                    Catch::Contains("broken.mhclo:8") && Catch::Contains("99999"));
}

}  // namespace
}  // namespace stagecap
