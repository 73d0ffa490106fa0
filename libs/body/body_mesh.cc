#include "body/body_mesh.h"

#include <cmath>

#include <Eigen/Geometry>
#include <Eigen/LU>

#include "body/materials.h"
#include "core/options.h"

namespace stagecap {
namespace {

using Vec3 = Eigen::Vector3d;

// Triangles of a closed surface made of `rings` rings of `n` vertices
// (vertex r * n + k), capped by fans to the poles `first_pole` (before ring 0)
// and `last_pole` (after the last ring); counter-clockwise seen from outside
// when the rings wind counter-clockwise about the direction of travel.
std::vector<Eigen::Vector3i> ClosedRingFaces(int rings, int n, int first_pole, int last_pole) {
  std::vector<Eigen::Vector3i> faces;
  for (int r = 0; r + 1 < rings; ++r) {
    for (int k = 0; k < n; ++k) {
      const int a = r * n + k, b = r * n + (k + 1) % n, c = (r + 1) * n + k,
                d = (r + 1) * n + (k + 1) % n;
      faces.emplace_back(a, b, d);
      faces.emplace_back(a, d, c);
    }
  }
  for (int k = 0; k < n; ++k) {
    faces.emplace_back(first_pole, (k + 1) % n, k);
    faces.emplace_back(last_pole, (rings - 1) * n + k, (rings - 1) * n + (k + 1) % n);
  }
  return faces;
}

// Makes `m` one part named `name` with these faces, all labelled skin (parts
// relabel their faces afterwards).
void SetPartFaces(const std::vector<Eigen::Vector3i>& faces, const std::string& name, Mesh* m) {
  m->faces.resize(3, faces.size());
  for (size_t f = 0; f < faces.size(); ++f) m->faces.col(f) = faces[f];
  m->face_label.assign(faces.size(), kLabelSkin);
  m->face_part.assign(faces.size(), 0);
  m->part_names = {name};
}

// A closed tube along a polyline with radii (ax, ay) of a superellipse of
// exponent `n` at the polyline's points, linearly interpolated. `side` is a
// unit vector giving the ax direction at the start (transported along).
Mesh Tube(const std::vector<Vec3>& axis, const std::vector<Eigen::Vector2d>& radii,
          const Vec3& side, double exponent, const BodyMeshOptions& o, const std::string& name) {
  std::vector<double> arc = {0};
  for (size_t i = 1; i < axis.size(); ++i)
    arc.push_back(arc.back() + (axis[i] - axis[i - 1]).norm());
  const double length = arc.back();
  const int rings = std::max(3, static_cast<int>(std::ceil(length * o.samples_per_m)) + 1);
  const int n = o.ring_segments;
  Mesh m;
  m.vertices.resize(3, rings * n + 2);
  m.uvs.resize(2, rings * n + 2);
  Vec3 prev_dir = (axis[1] - axis[0]).normalized();
  Vec3 x_dir = (side - side.dot(prev_dir) * prev_dir).normalized();
  for (int r = 0; r < rings; ++r) {
    const double s = length * r / (rings - 1);
    size_t seg = 0;
    while (seg + 2 < axis.size() && arc[seg + 1] < s) ++seg;
    const double t =
        std::clamp((s - arc[seg]) / std::max(arc[seg + 1] - arc[seg], 1e-12), 0.0, 1.0);
    const Vec3 c = axis[seg] + t * (axis[seg + 1] - axis[seg]);
    const Eigen::Vector2d rad = o.girth_scale * ((1 - t) * radii[seg] + t * radii[seg + 1]);
    // Direction: average of adjacent segments near joints for smooth bends.
    Vec3 dir = (axis[seg + 1] - axis[seg]).normalized();
    const double blend = 0.04;
    if (seg + 2 < axis.size() && arc[seg + 1] - s < blend) {
      const double w = 0.5 * (1 - (arc[seg + 1] - s) / blend);
      dir = ((1 - w) * dir + w * (axis[seg + 2] - axis[seg + 1]).normalized()).normalized();
    } else if (seg > 0 && s - arc[seg] < blend) {
      const double w = 0.5 * (1 - (s - arc[seg]) / blend);
      dir = ((1 - w) * dir + w * (axis[seg] - axis[seg - 1]).normalized()).normalized();
    }
    // Parallel transport of the side vector.
    x_dir = (x_dir - x_dir.dot(dir) * dir).normalized();
    prev_dir = dir;
    const Vec3 y_dir = dir.cross(x_dir);
    for (int k = 0; k < n; ++k) {
      const double a = 2 * M_PI * k / n;
      const double ca = std::cos(a), sa = std::sin(a);
      const double ex = std::copysign(std::pow(std::abs(ca), 2.0 / exponent), ca);
      const double ey = std::copysign(std::pow(std::abs(sa), 2.0 / exponent), sa);
      m.vertices.col(r * n + k) = c + rad.x() * ex * x_dir + rad.y() * ey * y_dir;
      m.uvs.col(r * n + k) = Eigen::Vector2d(a * 0.5 * (rad.x() + rad.y()), s);
    }
  }
  const int bottom = rings * n, top = rings * n + 1;
  m.vertices.col(bottom) = axis.front();
  m.vertices.col(top) = axis.back();
  m.uvs.col(bottom) = Eigen::Vector2d(0, 0);
  m.uvs.col(top) = Eigen::Vector2d(0, length);
  // Orientation: x_dir, y_dir, dir is right-handed, so (a, b, d) winds
  // counter-clockwise seen from outside.
  SetPartFaces(ClosedRingFaces(rings, n, bottom, top), name, &m);
  return m;
}

// A closed superellipsoid with semi-axes along the columns of `axes`.
Mesh Ellipsoid(const Vec3& center, const Eigen::Matrix3d& axes, const Vec3& radii, double exponent,
               const BodyMeshOptions& o, const std::string& name) {
  const int slices = o.ring_segments;
  const int stacks = std::max(4, o.ring_segments / 2);
  Mesh m;
  m.vertices.resize(3, (stacks - 1) * slices + 2);
  m.uvs.resize(2, m.vertices.cols());
  const double r_mean = radii.mean() * o.girth_scale;
  auto se = [&](double c) { return std::copysign(std::pow(std::abs(c), 2.0 / exponent), c); };
  for (int i = 1; i < stacks; ++i) {
    const double phi = M_PI * i / stacks - M_PI / 2;  // latitude
    for (int k = 0; k < slices; ++k) {
      const double th = 2 * M_PI * k / slices;
      const Vec3 p(se(std::cos(phi)) * se(std::cos(th)), se(std::cos(phi)) * se(std::sin(th)),
                   se(std::sin(phi)));
      m.vertices.col((i - 1) * slices + k) =
          center + axes * (o.girth_scale * radii.cwiseProduct(p));
      m.uvs.col((i - 1) * slices + k) = Eigen::Vector2d(th * r_mean, (phi + M_PI / 2) * r_mean);
    }
  }
  const int south = (stacks - 1) * slices, north = south + 1;
  m.vertices.col(south) = center - axes.col(2) * radii.z() * o.girth_scale;
  m.vertices.col(north) = center + axes.col(2) * radii.z() * o.girth_scale;
  m.uvs.col(south) = Eigen::Vector2d(0, 0);
  m.uvs.col(north) = Eigen::Vector2d(0, M_PI * r_mean);
  std::vector<Eigen::Vector3i> faces = ClosedRingFaces(stacks - 1, slices, south, north);
  if (axes.determinant() < 0) {
    for (auto& f : faces) std::swap(f[1], f[2]);
  }
  SetPartFaces(faces, name, &m);
  return m;
}

// Per-face label from the face centroid.
template <typename Fn>
void LabelFaces(Mesh* m, Fn label_of_point) {
  for (int f = 0; f < m->num_faces(); ++f) {
    const Vec3 c = (m->vertices.col(m->faces(0, f)) + m->vertices.col(m->faces(1, f)) +
                    m->vertices.col(m->faces(2, f))) /
                   3;
    m->face_label[f] = label_of_point(c);
  }
}

}  // namespace

bool BodyMeshOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(ring_segments, 6);
  STAGECAP_CHECK_OPTION_GT(samples_per_m, 0.0);
  STAGECAP_CHECK_OPTION_GT(girth_scale, 0.0);
  STAGECAP_CHECK_OPTION_GE(sleeve_fraction, 0.0);
  STAGECAP_CHECK_OPTION_LE(sleeve_fraction, 2.0);
  STAGECAP_CHECK_OPTION_GE(trouser_fraction, 0.0);
  STAGECAP_CHECK_OPTION_LE(trouser_fraction, 1.0);
  return true;
}

BodyMeshOptions LowResBodyMeshOptions() {
  BodyMeshOptions o;
  o.ring_segments = 10;
  o.samples_per_m = 12;
  return o;
}

Mesh GenerateBodyMesh(const Skeleton& skeleton, const BodyMeshOptions& o) {
  ThrowIfInvalid(o, "BodyMeshOptions");
  const SkeletonState rest = skeleton.ForwardKinematics(skeleton.RestPose());
  auto P = [&](const char* name) {
    const int j = skeleton.JointIndex(name);
    if (j < 0)
      throw std::invalid_argument(std::string("GenerateBodyMesh: skeleton lacks joint ") + name);
    return Vec3(rest.world_p[j]);
  };
  const Vec3 X = Vec3::UnitX(), Y = Vec3::UnitY(), Z = Vec3::UnitZ();
  const Vec3 pelvis = P("pelvis"), spine = P("spine"), chest = P("chest"), neck = P("neck"),
             head = P("head"), head_top = P("head_top");
  const double shoulder_half = 0.5 * std::abs(P("l_shoulder").x() - P("r_shoulder").x());
  const double hip_half = 0.5 * std::abs(P("l_hip").x() - P("r_hip").x());
  const double waist_z = spine.z() - 0.02;

  Mesh body;
  // Torso from the crotch to the base of the neck.
  {
    const bool trouser_fraction_ok = o.trouser_fraction > 0;
    const Vec3 crotch = pelvis - Vec3(0, 0, 0.10) * (pelvis.z() - P("l_knee").z()) / 0.42;
    const Vec3 shoulders = neck - Vec3(0, 0.01, 0.035);
    std::vector<Vec3> axis = {crotch, pelvis, spine, chest, shoulders, neck + Vec3(0, 0, 0.01)};
    std::vector<Eigen::Vector2d> radii = {
        {hip_half + 0.05, 0.095},      {hip_half + 0.075, 0.11},      {hip_half + 0.05, 0.10},
        {shoulder_half - 0.02, 0.115}, {shoulder_half - 0.01, 0.085}, {0.06, 0.055}};
    Mesh torso = Tube(axis, radii, X, 3.0, o, "torso");
    LabelFaces(&torso, [&](const Vec3& c) {
      if (c.z() <= waist_z) return trouser_fraction_ok ? kLabelTrousers : kLabelSkin;
      return o.shirt ? kLabelShirt : kLabelSkin;
    });
    body.Append(torso);
  }
  // Neck.
  {
    Mesh n = Tube({neck - Vec3(0, 0, 0.04), head + Vec3(0, 0.005, 0.03)},
                  {{0.052, 0.05}, {0.05, 0.048}}, X, 2.0, o, "neck");
    LabelFaces(&n, [](const Vec3&) { return kLabelSkin; });
    body.Append(n);
  }
  // Head: an ellipsoid from just below the skull base to the top, hair cap.
  {
    const double h = (head_top - head).norm();
    const Vec3 centre = head + 0.5 * (head_top - head) + Vec3(0, 0.012, -0.01);
    Eigen::Matrix3d axes;
    axes << X, Y, Z;
    Mesh hd = Ellipsoid(centre, axes, Vec3(0.078, 0.098, 0.5 * h + 0.03), 2.0, o, "head");
    LabelFaces(&hd, [&](const Vec3& c) {
      const Vec3 d = c - centre;
      const bool top = d.z() > 0.035;
      const bool back = d.y() < -0.02 && d.z() > -0.06;
      return (top || back) ? kLabelHair : kLabelSkin;
    });
    body.Append(hd);
  }
  // Arms and hands.
  for (const char* side : {"l", "r"}) {
    const std::string s = side;
    const Vec3 sh = P((s + "_shoulder").c_str()), el = P((s + "_elbow").c_str()),
               wr = P((s + "_wrist").c_str()), hand = P((s + "_hand").c_str());
    const Vec3 start = sh + 0.35 * (P((s + "_clavicle").c_str()) - sh);  // inside the torso
    Mesh arm =
        Tube({start, sh, el, wr}, {{0.05, 0.05}, {0.05, 0.047}, {0.04, 0.037}, {0.029, 0.024}}, Z,
             2.0, o, s + "_arm");
    const double upper = (el - sh).norm();
    const Vec3 arm_dir = (el - sh).normalized();
    LabelFaces(&arm, [&](const Vec3& c) {
      return o.shirt && (c - sh).dot(arm_dir) < o.sleeve_fraction * upper ? kLabelShirt
                                                                          : kLabelSkin;
    });
    body.Append(arm);
    const Vec3 dir = (hand - wr).normalized();
    const Vec3 flat = dir.cross(Z).normalized();  // palm width direction
    Eigen::Matrix3d axes;
    axes << dir, flat, dir.cross(flat);
    Mesh hnd = Ellipsoid(wr + 0.5 * (hand - wr), axes,
                         Vec3(0.55 * (hand - wr).norm(), 0.045, 0.022), 2.2, o, s + "_hand");
    LabelFaces(&hnd, [](const Vec3&) { return kLabelSkin; });
    body.Append(hnd);
  }
  // Legs and shoes.
  for (const char* side : {"l", "r"}) {
    const std::string s = side;
    const Vec3 hip = P((s + "_hip").c_str()), knee = P((s + "_knee").c_str()),
               ankle = P((s + "_ankle").c_str()), toe_end = P((s + "_toe_end").c_str());
    Mesh leg =
        Tube({hip + Vec3(0, 0, 0.05), hip, knee, ankle + Vec3(0, 0, 0.02)},
             {{0.08, 0.08}, {0.085, 0.085}, {0.052, 0.055}, {0.038, 0.04}}, X, 2.0, o, s + "_leg");
    // Trousers from the hip down to trouser_fraction of the hip-ankle length.
    const double hem_z = hip.z() - o.trouser_fraction * (hip.z() - ankle.z()) - 1e-9;
    LabelFaces(&leg, [&](const Vec3& c) {
      return o.trouser_fraction > 0 && c.z() >= hem_z ? kLabelTrousers : kLabelSkin;
    });
    body.Append(leg);
    // The shoe: from behind the heel to the toe tip, sole on the floor.
    const Vec3 heel(ankle.x(), ankle.y() - 0.06, 0.0);
    const Vec3 tip(toe_end.x(), toe_end.y(), 0.0);
    const double top = ankle.z() + 0.035;
    const Vec3 centre = 0.5 * (heel + tip) + Vec3(0, 0, 0.5 * top);
    Eigen::Matrix3d axes;
    const Vec3 fwd = (tip - heel).normalized();
    axes << fwd.cross(Z).normalized() * -1.0, fwd, Z;  // x right, y forward, z up
    if (axes.determinant() < 0) axes.col(0) *= -1.0;
    Mesh shoe = Ellipsoid(centre, axes, Vec3(0.05, 0.5 * (tip - heel).norm(), 0.5 * top), 3.0, o,
                          s + "_shoe");
    LabelFaces(&shoe, [&](const Vec3&) { return o.shoes ? kLabelShoes : kLabelSkin; });
    body.Append(shoe);
  }
  body.ComputeNormals();
  return body;
}

}  // namespace stagecap
