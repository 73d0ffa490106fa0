// Tests of the generated default actor: mesh, skinning, SoG, renderer, actor file.
#include <fstream>
#include <map>
#include <random>
#include <set>

#include <catch2/catch.hpp>
#include <opencv2/imgproc.hpp>

#include "body/actor.h"
#include "body/render.h"
#include "core/camera_ring.h"
#include "support/shared_data.h"

namespace stagecap {
namespace {

const Actor& TestActor() {
  static const Actor actor = BuildDefaultActor();
  return actor;
}

Eigen::VectorXd SetDof(const Skeleton& s, Eigen::VectorXd q, const std::string& joint, int k,
                       double value) {
  q(s.joint(s.JointIndex(joint)).dofs[k]) = value;
  return q;
}

// A few poses: rest, arms down, a step, a reach.
std::vector<Eigen::VectorXd> TestPoses(const Skeleton& s) {
  std::vector<Eigen::VectorXd> poses;
  Eigen::VectorXd q = s.RestPose();
  poses.push_back(q);
  q = SetDof(s, q, "l_shoulder", 0, -1.3);
  q = SetDof(s, q, "r_shoulder", 0, 1.3);
  poses.push_back(q);
  q = SetDof(s, q, "l_hip", 0, 0.6);
  q = SetDof(s, q, "l_knee", 0, 0.9);
  q = SetDof(s, q, "r_elbow", 0, 1.2);
  q = SetDof(s, q, "pelvis", 3, 0.7);  // yaw
  poses.push_back(q);
  q = SetDof(s, q, "spine", 0, -0.4);
  q = SetDof(s, q, "l_shoulder", 1, -1.2);
  poses.push_back(q);
  return poses;
}

TEST_CASE("default actor mesh: closed parts, every material, sane size") {
  const Actor& a = TestActor();
  const Mesh& m = a.mesh;
  REQUIRE_NOTHROW(m.Validate("default"));
  CHECK(m.num_vertices() > 5000);
  // Each part is closed: every edge is shared by exactly two of its faces.
  std::map<std::tuple<int, int, int>, int> edges;
  for (int f = 0; f < m.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int i = m.faces(k, f), j = m.faces((k + 1) % 3, f);
      edges[{m.face_part[f], std::min(i, j), std::max(i, j)}]++;
    }
  }
  int open = 0;
  for (const auto& [e, n] : edges) open += n != 2;
  CHECK(open == 0);
  std::set<int> labels(m.face_label.begin(), m.face_label.end());
  CHECK(labels == std::set<int>{kLabelSkin, kLabelHair, kLabelShirt, kLabelTrousers, kLabelShoes});
  const Eigen::Vector3d lo = m.vertices.rowwise().minCoeff(), hi = m.vertices.rowwise().maxCoeff();
  CHECK(lo.z() == Approx(0.0).margin(0.01));  // soles on the floor
  CHECK(hi.z() == Approx(1.80).margin(0.05));
  CHECK(hi.x() - lo.x() > 1.5);  // T-pose arm span
}

TEST_CASE("bone-heat skinning: convex weights, local influence") {
  const Actor& a = TestActor();
  const SkinWeights& w = a.weights;
  REQUIRE(w.num_vertices() == a.mesh.num_vertices());
  for (int v = 0; v < w.num_vertices(); ++v) {
    double sum = 0;
    for (int k = 0; k < kMaxInfluences; ++k) {
      CHECK(w.weight[v][k] >= 0.0f);
      sum += w.weight[v][k];
    }
    REQUIRE(sum == Approx(1.0).margin(1e-5));
  }
  // Posing the left arm moves only left-arm and shoulder vertices.
  const Skeleton& s = a.skeleton;
  const SkeletonState rest = s.ForwardKinematics(s.RestPose());
  Eigen::VectorXd q = SetDof(s, s.RestPose(), "l_shoulder", 0, -1.0);
  q = SetDof(s, q, "l_elbow", 0, 1.0);
  PosedMesh posed, still;
  a.PoseMesh(s.ForwardKinematics(q), &posed);
  a.PoseMesh(rest, &still);
  CHECK((still.vertices - a.mesh.vertices).cwiseAbs().maxCoeff() < 1e-12);
  const double l_shoulder_x = rest.world_p[s.JointIndex("l_shoulder")].x();
  double far_max = 0, arm_max = 0;
  for (int v = 0; v < a.mesh.num_vertices(); ++v) {
    const double d = (posed.vertices.col(v) - a.mesh.vertices.col(v)).norm();
    const Eigen::Vector3d p = a.mesh.vertices.col(v);
    if (p.x() > l_shoulder_x + 0.25 || p.z() < 1.0)
      far_max = std::max(far_max, d);  // torso-far: right side, legs
    if (p.x() < l_shoulder_x - 0.2) arm_max = std::max(arm_max, d);
  }
  INFO("far " << far_max << " m, arm " << arm_max << " m");
  CHECK(far_max < 1e-6);
  CHECK(arm_max > 0.2);
}

TEST_CASE("SoG body: 40-80 Gaussians inside the mesh covering the silhouette") {
  const Actor& a = TestActor();
  INFO(a.sog.size() << " Gaussians");
  CHECK(a.sog.size() >= 40);
  CHECK(a.sog.size() <= 80);
  const SkeletonState rest = a.skeleton.ForwardKinematics(a.skeleton.RestPose());
  std::vector<Eigen::Vector3d> centres;
  a.sog.Centers(rest, &centres);
  int outside = 0;
  for (const auto& c : centres) outside += IsInsideMesh(a.mesh, c) ? 0 : 1;
  CHECK(outside == 0);
  std::set<int> labels;
  for (const auto& g : a.sog.gaussians) labels.insert(g.label);
  CHECK(labels.size() == 5);

  CameraRingOptions ring;
  ring.num_cameras = 3;
  const SogCoverage m = MeasureSogCoverage(a, TestPoses(a.skeleton), MakeCameraRing(ring));
  const double worst_cover = m.worst_coverage, worst_spill = m.worst_spill;
  INFO("worst coverage " << worst_cover << ", worst spill " << worst_spill);
  CHECK(worst_cover >= 0.90);
  CHECK(worst_spill <= 0.10);
}

TEST_CASE("renderer: a cube and a sphere cover exactly the expected pixels") {
  Camera cam;
  cam.width = 640;
  cam.height = 480;
  cam.fx = cam.fy = 450;
  cam.cx = 319.5;
  cam.cy = 239.5;
  // Unit cube centred 5 m in front of the camera: the front face (z = 4.5 m)
  // spans 450 / 4.5 = 100 px; pixel centres 270..369 x 190..289.
  Mesh cube;
  cube.vertices.resize(3, 8);
  for (int i = 0; i < 8; ++i) {
    cube.vertices.col(i) =
        Eigen::Vector3d((i & 1) ? 0.5 : -0.5, (i & 2) ? 0.5 : -0.5, 5.0 + ((i & 4) ? 0.5 : -0.5));
  }
  const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4},
                           {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
  cube.faces.resize(3, 12);
  for (int q = 0; q < 6; ++q) {
    cube.faces.col(2 * q) = Eigen::Vector3i(quads[q][0], quads[q][1], quads[q][2]);
    cube.faces.col(2 * q + 1) = Eigen::Vector3i(quads[q][0], quads[q][2], quads[q][3]);
  }
  cube.face_label.assign(12, 7);
  MeshView view;
  view.vertices_world = &cube.vertices;
  view.faces = &cube.faces;
  view.face_label = &cube.face_label;
  view.cull_back_faces = false;
  RenderTarget t;
  t.Reset(640, 480, true, true);
  RenderMesh(cam, view, Lighting{}, &t);
  CHECK(cv::countNonZero(t.labels) == 100 * 100);
  CHECK(cv::countNonZero(t.labels(cv::Rect(270, 190, 100, 100))) == 100 * 100);
  CHECK(t.depth.at<float>(240, 320) == Approx(4.5f));
  CHECK(t.labels.at<std::uint8_t>(240, 320) == 7);

  // Sphere of radius 0.5 m at 5 m: the silhouette is the disc of angular
  // radius asin(0.1); count pixels whose ray hits the sphere.
  Mesh sphere;
  {
    const int n = 128;
    sphere.vertices.resize(3, (n - 1) * 2 * n + 2);
    int v = 0;
    for (int i = 1; i < n; ++i)
      for (int k = 0; k < 2 * n; ++k) {
        const double phi = M_PI * i / n - M_PI / 2, th = M_PI * k / n;
        sphere.vertices.col(v++) =
            Eigen::Vector3d(0, 0, 5) + 0.5 * Eigen::Vector3d(std::cos(phi) * std::cos(th),
                                                             std::cos(phi) * std::sin(th),
                                                             std::sin(phi));
      }
    sphere.vertices.col(v++) = Eigen::Vector3d(0, 0, 4.5);
    sphere.vertices.col(v++) = Eigen::Vector3d(0, 0, 5.5);
    std::vector<Eigen::Vector3i> f;
    for (int i = 0; i + 2 < n; ++i)
      for (int k = 0; k < 2 * n; ++k) {
        const int a = i * 2 * n + k, b = i * 2 * n + (k + 1) % (2 * n), c = a + 2 * n,
                  d = b + 2 * n;
        f.emplace_back(a, b, d);
        f.emplace_back(a, d, c);
      }
    const int south = (n - 1) * 2 * n, north = south + 1;
    for (int k = 0; k < 2 * n; ++k) {
      f.emplace_back(south, (k + 1) % (2 * n), k);
      f.emplace_back(north, (n - 2) * 2 * n + k, (n - 2) * 2 * n + (k + 1) % (2 * n));
    }
    sphere.faces.resize(3, f.size());
    for (size_t i = 0; i < f.size(); ++i) sphere.faces.col(i) = f[i];
    sphere.face_label.assign(f.size(), 3);
  }
  view.vertices_world = &sphere.vertices;
  view.faces = &sphere.faces;
  view.face_label = &sphere.face_label;
  t.Reset(640, 480, false, true);
  RenderMesh(cam, view, Lighting{}, &t);
  int expected = 0;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      const Eigen::Vector3d d =
          Eigen::Vector3d((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1).normalized();
      if (d.z() > std::cos(std::asin(0.1))) ++expected;
    }
  const int got = cv::countNonZero(t.labels);
  INFO("sphere: " << got << " px, expected " << expected);
  CHECK(std::abs(got - expected) <= 0.01 * expected);  // the tessellation is inscribed
  CHECK(t.depth.at<float>(240, 320) == Approx(4.5f).epsilon(1e-3));
}

// The prior's rasteriser against RenderMesh: the actor's reduced mesh in four
// poses, every camera of a distorted ring, at the prior's size (a quarter of
// VGA) and at full VGA, drawn into a window and into the whole image. The
// same coverage rule term for term: the same label map, pixel for pixel.
TEST_CASE("RasterizeMeshLabels draws RenderMesh's label map") {
  const Actor& a = TestActor();
  CameraRingOptions ring;
  ring.look_at_world = {0, 0, 0.95};
  ring.distortion = {-0.08, 0.01, 0, 0, 0};
  const auto cams = MakeCameraRing(ring);
  int foreground = 0, differing = 0;
  for (const Eigen::VectorXd& q : TestPoses(a.skeleton)) {
    PosedMesh posed;
    a.PoseMesh(a.skeleton.ForwardKinematics(q), &posed, /*low_res=*/true);
    const MeshView view = a.View(posed, /*low_res=*/true);
    for (const Camera& full : cams) {
      for (const double k : {0.25, 1.0}) {
        Camera cam = full;
        cam.width = static_cast<int>(full.width * k);
        cam.height = static_cast<int>(full.height * k);
        cam.fx *= k;
        cam.fy *= k;
        cam.cx = (full.cx + 0.5) * k - 0.5;
        cam.cy = (full.cy + 0.5) * k - 0.5;
        RenderTarget ref;
        ref.Reset(cam.width, cam.height, false, true);
        RenderMesh(cam, view, Lighting{}, &ref);
        ProjectedVertices pv;
        REQUIRE(ProjectMeshVertices(cam, posed.vertices, &pv));
        // The whole image, and a window around the body offset from the origin.
        const cv::Rect body = cv::boundingRect(ref.labels > 0);
        REQUIRE(body.area() > 100);
        for (const cv::Rect& w :
             {cv::Rect(0, 0, cam.width, cam.height),
              cv::Rect(body.x - 2, body.y - 3, body.width + 5, body.height + 4) &
                  cv::Rect(0, 0, cam.width, cam.height)}) {
          RenderTarget t;
          t.Reset(w.width, w.height, false, true);
          RasterizeMeshLabels(cam, view, pv, w.tl(), &t);
          const cv::Mat expected = ref.labels(w);
          foreground += cv::countNonZero(expected);
          differing += cv::countNonZero(t.labels != expected);
        }
      }
    }
  }
  INFO(differing << " of " << foreground << " foreground pixels differ");
  CHECK(foreground > 100000);
  CHECK(differing == 0);
}

TEST_CASE("the actor's label maps contain every material, colour responds to light") {
  const Actor& a = TestActor();
  const auto cams = MakeCameraRing(CameraRingOptions{});
  const SkeletonState st = a.skeleton.ForwardKinematics(TestPoses(a.skeleton)[1]);
  PosedMesh posed;
  a.PoseMesh(st, &posed);
  std::set<int> seen;
  for (const Camera& cam : cams) {
    RenderTarget t;
    t.Reset(cam.width, cam.height, true, true);
    RenderMesh(cam, a.View(posed), Lighting{}, &t);
    for (int y = 0; y < t.labels.rows; ++y)
      for (int x = 0; x < t.labels.cols; ++x) seen.insert(t.labels.at<std::uint8_t>(y, x));
  }
  CHECK(seen == std::set<int>{0, 1, 2, 3, 4, 5});
  // Doubling the light doubles the colour.
  const Camera& cam = cams[0];
  Lighting dim, bright;
  dim.ambient_rgb = Eigen::Vector3d::Constant(0.2);
  bright.ambient_rgb = Eigen::Vector3d::Constant(0.4);
  RenderTarget t1, t2;
  t1.Reset(cam.width, cam.height, true, true);
  t2.Reset(cam.width, cam.height, true, true);
  RenderMesh(cam, a.View(posed), dim, &t1);
  RenderMesh(cam, a.View(posed), bright, &t2);
  CHECK(cv::sum(t2.color)[0] == Approx(2 * cv::sum(t1.color)[0]).epsilon(1e-4));
}

TEST_CASE("actor files round trip") {
  const Actor& a = TestActor();
  const auto dir = testing::MakeTempDir("actor_round_trip");
  SaveActor(a, dir / "actor.yaml");
  const Actor b = LoadActor(dir / "actor.yaml");
  CHECK(b.mesh.num_vertices() == a.mesh.num_vertices());
  CHECK(b.mesh.face_label == a.mesh.face_label);
  CHECK(b.low_res_mesh.num_faces() == a.low_res_mesh.num_faces());
  REQUIRE(b.sog.size() == a.sog.size());
  for (int i = 0; i < a.sog.size(); ++i) {
    CHECK((b.sog.gaussians[i].offset_m - a.sog.gaussians[i].offset_m).norm() < 1e-9);
    CHECK(b.sog.gaussians[i].label == a.sog.gaussians[i].label);
  }
  CHECK(b.skeleton.num_dofs() == a.skeleton.num_dofs());
  CHECK(b.sog_refined == a.sog_refined);
  {
    Actor refined = a;
    refined.sog_refined = true;
    SaveActor(refined, dir / "refined.yaml");
    CHECK(LoadActor(dir / "refined.yaml").sog_refined);
  }
  // Same pose, same labels.
  const auto cam = MakeCameraRing(CameraRingOptions{})[0];
  const Eigen::VectorXd q = TestPoses(a.skeleton)[2];
  PosedMesh pa, pb;
  a.PoseMesh(a.skeleton.ForwardKinematics(q), &pa);
  b.PoseMesh(b.skeleton.ForwardKinematics(q), &pb);
  CHECK((pa.vertices - pb.vertices).cwiseAbs().maxCoeff() < 1e-4);
  // Bad input: unknown key, missing mesh file.
  std::ofstream(dir / "typo.yaml") << "stagecap_actor: 1\nskeletn: {}\n";
  CHECK_THROWS_WITH(LoadActor(dir / "typo.yaml"),
                    Catch::Contains("typo.yaml") && Catch::Contains("skeletn"));
  CHECK_THROWS_WITH(LoadActor(dir / "none.yaml"), Catch::Contains("none.yaml"));
}

TEST_CASE("OBJ files with broken indices are rejected with file and line") {
  const auto dir = testing::MakeTempDir("obj_bad");
  std::ofstream(dir / "bad.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n";
  CHECK_THROWS_WITH(ReadObj(dir / "bad.obj"),
                    Catch::Contains("bad.obj:5") && Catch::Contains("out of range"));
  std::ofstream(dir / "nan.obj") << "v 0 0 x\n";
  CHECK_THROWS_WITH(ReadObj(dir / "nan.obj"), Catch::Contains("nan.obj:1"));
  std::ofstream(dir / "quad.obj") << "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
  const ObjData ok = ReadObj(dir / "quad.obj");
  CHECK(ok.mesh.num_faces() == 2);
}

}  // namespace
}  // namespace stagecap
