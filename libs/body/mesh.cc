#include "body/mesh.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include <Eigen/Geometry>
#include <fmt/format.h>

namespace stagecap {

void Mesh::Append(const Mesh& o) {
  const int v0 = num_vertices();
  const int f0 = num_faces();
  const int p0 = static_cast<int>(part_names.size());
  vertices.conservativeResize(3, v0 + o.num_vertices());
  vertices.rightCols(o.num_vertices()) = o.vertices;
  if (o.normals.cols() == o.num_vertices() && (normals.cols() == v0)) {
    normals.conservativeResize(3, v0 + o.num_vertices());
    normals.rightCols(o.num_vertices()) = o.normals;
  } else {
    normals.resize(3, 0);
  }
  if (o.uvs.cols() == o.num_vertices() && uvs.cols() == v0) {
    uvs.conservativeResize(2, v0 + o.num_vertices());
    uvs.rightCols(o.num_vertices()) = o.uvs;
  } else {
    uvs.resize(2, 0);
  }
  faces.conservativeResize(3, f0 + o.num_faces());
  faces.rightCols(o.num_faces()) = o.faces.array() + v0;
  face_label.insert(face_label.end(), o.face_label.begin(), o.face_label.end());
  face_label.resize(faces.cols(), 0);
  for (int f = 0; f < o.num_faces(); ++f) {
    face_part.push_back(p0 + (f < static_cast<int>(o.face_part.size()) ? o.face_part[f] : 0));
  }
  part_names.insert(part_names.end(), o.part_names.begin(), o.part_names.end());
  if (o.part_names.empty()) part_names.push_back("part");
}

void Mesh::ComputeNormals() {
  normals = Eigen::Matrix3Xd::Zero(3, num_vertices());
  for (int f = 0; f < num_faces(); ++f) {
    const Eigen::Vector3d a = vertices.col(faces(0, f)), b = vertices.col(faces(1, f)),
                          c = vertices.col(faces(2, f));
    const Eigen::Vector3d n = (b - a).cross(c - a);  // |n| = 2 area
    for (int k = 0; k < 3; ++k) normals.col(faces(k, f)) += n;
  }
  for (int v = 0; v < num_vertices(); ++v) {
    const double len = normals.col(v).norm();
    if (len > 0) normals.col(v) /= len;
  }
}

void Mesh::Validate(const std::string& source) const {
  if (faces.size() > 0 && (faces.minCoeff() < 0 || faces.maxCoeff() >= num_vertices())) {
    throw MeshError(
        fmt::format("{}: face index out of range (mesh has {} vertices)", source, num_vertices()));
  }
  if (static_cast<int>(face_label.size()) != num_faces()) {
    throw MeshError(
        fmt::format("{}: {} face labels for {} faces", source, face_label.size(), num_faces()));
  }
  if (normals.cols() != 0 && normals.cols() != num_vertices()) {
    throw MeshError(
        fmt::format("{}: {} normals for {} vertices", source, normals.cols(), num_vertices()));
  }
  if (uvs.cols() != 0 && uvs.cols() != num_vertices()) {
    throw MeshError(fmt::format("{}: {} uvs for {} vertices", source, uvs.cols(), num_vertices()));
  }
}

namespace {

// Moller-Trumbore; counts hits with t > 0.
bool RayHitsTriangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                     const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a;
  const Eigen::Vector3d p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-14) return false;
  const double inv = 1.0 / det;
  const Eigen::Vector3d s = o - a;
  const double u = s.dot(p) * inv;
  if (u < 0 || u > 1) return false;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = d.dot(q) * inv;
  if (v < 0 || u + v > 1) return false;
  return e2.dot(q) * inv > 0;
}

}  // namespace

bool IsInsideMesh(const Mesh& mesh, const Eigen::Vector3d& p) {
  const int parts = std::max<int>(1, static_cast<int>(mesh.part_names.size()));
  const Eigen::Vector3d dirs[3] = {Eigen::Vector3d(0.5773, 0.5774, 0.5775).normalized(),
                                   Eigen::Vector3d(-0.2113, 0.7887, -0.5774).normalized(),
                                   Eigen::Vector3d(0.8165, -0.4082, 0.4083).normalized()};
  std::vector<std::array<int, 3>> hits(parts, {0, 0, 0});
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int part = mesh.face_part.empty() ? 0 : mesh.face_part[f];
    const Eigen::Vector3d a = mesh.vertices.col(mesh.faces(0, f)),
                          b = mesh.vertices.col(mesh.faces(1, f)),
                          c = mesh.vertices.col(mesh.faces(2, f));
    for (int k = 0; k < 3; ++k) hits[part][k] += RayHitsTriangle(p, dirs[k], a, b, c) ? 1 : 0;
  }
  for (const auto& h : hits) {
    if ((h[0] % 2) + (h[1] % 2) + (h[2] % 2) >= 2) return true;
  }
  return false;
}

namespace {

bool ParseDouble(std::string_view s, double* v) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
  return ec == std::errc() && ptr == s.data() + s.size();
}

}  // namespace

ObjData ReadObj(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw MeshError(fmt::format("{}: cannot open OBJ file", path.string()));
  ObjData out;
  std::vector<Eigen::Vector3d> v;
  std::vector<Eigen::Vector2d> vt;
  std::vector<Eigen::Vector3d> vn;
  std::vector<int> face_vt;
  std::vector<std::array<int, 3>> tris;
  std::string group, material, line;
  int line_number = 0;
  auto fail = [&](const std::string& msg) {
    throw MeshError(fmt::format("{}:{}: {}", path.string(), line_number, msg));
  };
  std::vector<std::array<int, 3>> tri_vt;
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string tag;
    if (!(ls >> tag) || tag[0] == '#') continue;
    auto read_numbers = [&](int n) {
      std::vector<double> values;
      std::string t;
      for (int i = 0; i < n; ++i) {
        double x = 0;
        if (!(ls >> t) || !ParseDouble(t, &x)) fail(fmt::format("'{}' expects {} numbers", tag, n));
        values.push_back(x);
      }
      return values;
    };
    if (tag == "v") {
      const auto x = read_numbers(3);
      v.emplace_back(x[0], x[1], x[2]);
    } else if (tag == "vt") {
      const auto x = read_numbers(2);
      vt.emplace_back(x[0], x[1]);
    } else if (tag == "vn") {
      const auto x = read_numbers(3);
      vn.emplace_back(x[0], x[1], x[2]);
    } else if (tag == "g" || tag == "o") {
      ls >> group;
    } else if (tag == "usemtl") {
      ls >> material;
    } else if (tag == "f") {
      std::vector<int> poly, poly_vt;
      std::string t;
      while (ls >> t) {
        const auto slash = t.find('/');
        const std::string vi = t.substr(0, slash);
        double idx = 0;
        if (!ParseDouble(vi, &idx) || idx == 0 || idx != std::floor(idx))
          fail(fmt::format("bad vertex index '{}'", t));
        // 1-based, or negative from the end; range-checked before converting.
        const double vz = static_cast<double>(v.size());
        const double zero_based = idx > 0 ? idx - 1 : vz + idx;
        if (!(zero_based >= 0 && zero_based < vz)) {
          fail(fmt::format("vertex index {} out of range (only {} vertices so far)", vi, v.size()));
        }
        const int i = static_cast<int>(zero_based);
        int ti = -1;
        if (slash != std::string::npos) {
          const auto slash2 = t.find('/', slash + 1);
          const std::string ts = t.substr(
              slash + 1, slash2 == std::string::npos ? std::string::npos : slash2 - slash - 1);
          if (!ts.empty()) {
            double tidx = 0;
            if (!ParseDouble(ts, &tidx) || tidx == 0 || tidx != std::floor(tidx))
              fail(fmt::format("bad texture index '{}'", t));
            const double tz = static_cast<double>(vt.size());
            const double tzero = tidx > 0 ? tidx - 1 : tz + tidx;
            if (!(tzero >= 0 && tzero < tz)) fail(fmt::format("texture index {} out of range", ts));
            ti = static_cast<int>(tzero);
          }
        }
        poly.push_back(i);
        poly_vt.push_back(ti);
      }
      if (poly.size() < 3) fail("a face needs at least 3 vertices");
      const int pidx = static_cast<int>(out.polygons.size());
      out.polygons.push_back(poly);
      for (size_t k = 1; k + 1 < poly.size(); ++k) {
        tris.push_back({poly[0], poly[k], poly[k + 1]});
        tri_vt.push_back({poly_vt[0], poly_vt[k], poly_vt[k + 1]});
        out.face_group.push_back(group);
        out.face_material.push_back(material);
        out.polygon_of_triangle.push_back(pidx);
      }
    }
  }
  if (v.empty()) fail("no vertices");
  Mesh& m = out.mesh;
  m.vertices.resize(3, v.size());
  for (size_t i = 0; i < v.size(); ++i) m.vertices.col(i) = v[i];
  m.faces.resize(3, tris.size());
  for (size_t f = 0; f < tris.size(); ++f)
    m.faces.col(f) = Eigen::Vector3i(tris[f][0], tris[f][1], tris[f][2]);
  // Parts from groups; labels from our own "usemtl label_<n>".
  m.face_label.assign(tris.size(), 0);
  m.face_part.assign(tris.size(), 0);
  std::map<std::string, int> part_of_group;
  for (size_t f = 0; f < tris.size(); ++f) {
    auto [it, inserted] =
        part_of_group.emplace(out.face_group[f], static_cast<int>(part_of_group.size()));
    if (inserted)
      m.part_names.push_back(out.face_group[f].empty() ? path.stem().string() : out.face_group[f]);
    m.face_part[f] = it->second;
    const std::string& mat = out.face_material[f];
    if (mat.rfind("label_", 0) == 0)
      m.face_label[f] = static_cast<std::uint8_t>(std::atoi(mat.c_str() + 6));
  }
  // Per-vertex uvs when the file has them (last reference wins; seams keep one side).
  if (!vt.empty()) {
    m.uvs = Eigen::Matrix2Xd::Zero(2, v.size());
    for (size_t f = 0; f < tris.size(); ++f) {
      for (int k = 0; k < 3; ++k) {
        if (tri_vt[f][k] >= 0) m.uvs.col(tris[f][k]) = vt[tri_vt[f][k]];
      }
    }
  }
  m.ComputeNormals();
  return out;
}

void WriteObj(const Mesh& mesh, const std::filesystem::path& path) {
  mesh.Validate(path.string());
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw MeshError(fmt::format("{}: cannot write OBJ file", path.string()));
  out << "# stagecap actor mesh: metres, z up; usemtl label_<n> is the material label\n";
  for (int i = 0; i < mesh.num_vertices(); ++i) {
    out << fmt::format("v {:.6f} {:.6f} {:.6f}\n", mesh.vertices(0, i), mesh.vertices(1, i),
                       mesh.vertices(2, i));
  }
  const bool has_uv = mesh.uvs.cols() == mesh.num_vertices();
  const bool has_n = mesh.normals.cols() == mesh.num_vertices();
  for (int i = 0; has_uv && i < mesh.num_vertices(); ++i) {
    out << fmt::format("vt {:.6f} {:.6f}\n", mesh.uvs(0, i), mesh.uvs(1, i));
  }
  for (int i = 0; has_n && i < mesh.num_vertices(); ++i) {
    out << fmt::format("vn {:.5f} {:.5f} {:.5f}\n", mesh.normals(0, i), mesh.normals(1, i),
                       mesh.normals(2, i));
  }
  int part = -1, label = -1;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int p = mesh.face_part.empty() ? 0 : mesh.face_part[f];
    if (p != part) {
      part = p;
      out << "g " << (p < static_cast<int>(mesh.part_names.size()) ? mesh.part_names[p] : "part")
          << "\n";
      label = -1;
    }
    if (mesh.face_label[f] != label) {
      label = mesh.face_label[f];
      out << "usemtl label_" << label << "\n";
    }
    out << "f";
    for (int k = 0; k < 3; ++k) {
      const int i = mesh.faces(k, f) + 1;
      if (has_uv && has_n)
        out << fmt::format(" {}/{}/{}", i, i, i);
      else if (has_uv)
        out << fmt::format(" {}/{}", i, i);
      else if (has_n)
        out << fmt::format(" {}//{}", i, i);
      else
        out << " " << i;
    }
    out << "\n";
  }
  if (!out) throw MeshError(fmt::format("{}: write failed", path.string()));
}

}  // namespace stagecap
