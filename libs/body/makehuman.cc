#include "body/makehuman.h"

#include <charconv>

#include <fstream>
#include <set>
#include <sstream>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "body/retarget.h"  // DefaultWorldFromBvh: MakeHuman shares the BVH axes
#include "core/logging.h"
#include "core/options.h"

namespace stagecap {
namespace {

nlohmann::json ReadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open", path.string()));
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(fmt::format("{}: invalid JSON: {}", path.string(), e.what()));
  }
}


// Metres per UV unit of a mesh (so textures keep a physical scale).
double UvScale(const Mesh& m) {
  double a3 = 0, a2 = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d p0 = m.vertices.col(m.faces(0, f)), p1 = m.vertices.col(m.faces(1, f)),
                          p2 = m.vertices.col(m.faces(2, f));
    a3 += 0.5 * (p1 - p0).cross(p2 - p0).norm();
    const Eigen::Vector2d u0 = m.uvs.col(m.faces(0, f)), u1 = m.uvs.col(m.faces(1, f)),
                          u2 = m.uvs.col(m.faces(2, f));
    const Eigen::Vector2d e1 = u1 - u0, e2 = u2 - u0;
    a2 += 0.5 * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
  }
  return a2 > 0 ? std::sqrt(a3 / a2) : 1.0;
}

// Keeps the faces selected by `keep` and the vertices they use.
Mesh Subset(const Mesh& m, const std::vector<bool>& keep, std::vector<int>* old_index) {
  std::vector<int> map(m.num_vertices(), -1);
  old_index->clear();
  std::vector<int> faces;
  for (int f = 0; f < m.num_faces(); ++f) {
    if (!keep[f]) continue;
    faces.push_back(f);
    for (int k = 0; k < 3; ++k) {
      int& v = map[m.faces(k, f)];
      if (v < 0) {
        v = static_cast<int>(old_index->size());
        old_index->push_back(m.faces(k, f));
      }
    }
  }
  Mesh out;
  out.vertices.resize(3, old_index->size());
  out.uvs.resize(2, m.uvs.cols() ? old_index->size() : 0);
  for (size_t i = 0; i < old_index->size(); ++i) {
    out.vertices.col(i) = m.vertices.col((*old_index)[i]);
    if (m.uvs.cols()) out.uvs.col(i) = m.uvs.col((*old_index)[i]);
  }
  out.faces.resize(3, faces.size());
  for (size_t i = 0; i < faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) out.faces(k, i) = map[m.faces(k, faces[i])];
  }
  out.face_label.assign(faces.size(), 0);
  out.face_part.assign(faces.size(), 0);
  return out;
}

}  // namespace

Mhclo ReadMhclo(const std::filesystem::path& path, int num_base_vertices) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open .mhclo file", path.string()));
  Mhclo m;
  std::string line;
  int ln = 0;
  enum { kHeader, kVerts, kDelete, kOther } mode = kHeader;
  auto fail = [&](const std::string& msg) {
    throw std::runtime_error(fmt::format("{}:{}: {}", path.string(), ln, msg));
  };
  auto check_vertex = [&](double v) {
    if (v < 0 || v >= num_base_vertices || v != std::floor(v)) {
      fail(fmt::format("base-mesh vertex {} does not exist (the base mesh has {} vertices)", v,
                       num_base_vertices));
    }
    return static_cast<int>(v);
  };
  bool have_scale[3] = {false, false, false};
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string first;
    ls >> first;
    if (first == "verts") {
      mode = kVerts;
      continue;
    }
    if (first == "delete_verts") {
      mode = kDelete;
      continue;
    }
    if (std::isalpha(static_cast<unsigned char>(first[0]))) {
      mode = mode == kHeader ? kHeader : kOther;
      if (first == "obj_file") ls >> m.obj_file;
      const int axis = first == "x_scale"   ? 0
                       : first == "y_scale" ? 1
                       : first == "z_scale" ? 2
                                            : -1;
      if (axis >= 0) {
        double a, b, r;
        if (!(ls >> a >> b >> r) || !(r > 0)) fail(first + ": expected 'v1 v2 reference'");
        m.scale[axis] = {static_cast<double>(check_vertex(a)), static_cast<double>(check_vertex(b)),
                         r};
        have_scale[axis] = true;
      }
      continue;
    }
    if (mode == kVerts) {
      std::vector<double> x;
      std::istringstream all(line);
      double d;
      while (all >> d) x.push_back(d);
      Mhclo::Binding b;
      if (x.size() == 1) {
        b.v = {check_vertex(x[0]), check_vertex(x[0]), check_vertex(x[0])};
        b.w = {1, 0, 0};
      } else if (x.size() == 9) {
        for (int k = 0; k < 3; ++k) {
          b.v[k] = check_vertex(x[k]);
          b.w[k] = x[3 + k];
        }
        b.offset = Eigen::Vector3d(x[6], x[7], x[8]);
      } else {
        fail(fmt::format("a vertex binding needs 1 or 9 numbers, got {}", x.size()));
      }
      m.bindings.push_back(b);
    } else if (mode == kDelete) {
      std::istringstream all(line);
      std::vector<std::string> tok;
      std::string t;
      while (all >> t) tok.push_back(t);
      auto number = [&](const std::string& t) {
        double v = 0;
        const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
        if (ec != std::errc() || ptr != t.data() + t.size())
          fail(fmt::format("delete_verts: expected a vertex index, got '{}'", t));
        return v;
      };
      for (size_t i = 0; i < tok.size(); ++i) {
        if (i + 2 < tok.size() && tok[i + 1] == "-") {
          const int a = check_vertex(number(tok[i])), b = check_vertex(number(tok[i + 2]));
          for (int v = a; v <= b; ++v) m.delete_verts.push_back(v);
          i += 2;
        } else {
          m.delete_verts.push_back(check_vertex(number(tok[i])));
        }
      }
    }
  }
  if (m.obj_file.empty()) fail("missing obj_file");
  if (m.bindings.empty()) fail("no vertex bindings (missing 'verts' section)");
  for (int k = 0; k < 3; ++k) {
    if (!have_scale[k]) fail(fmt::format("missing {}_scale", "xyz"[k]));
  }
  return m;
}

bool MakeHumanOptions::Check() const {
  STAGECAP_CHECK_OPTION(skinning.Check());
  STAGECAP_CHECK_OPTION(sog.Check());
  return true;
}

int MakeHumanBoneToJoint(const std::string& bone, const std::map<std::string, std::string>& parents,
                         const Skeleton& s) {
  static const std::map<std::string, std::string> kDirect = {{"root", "pelvis"},
                                                             {"spine05", "pelvis"},
                                                             {"spine04", "pelvis"},
                                                             {"pelvis.L", "pelvis"},
                                                             {"pelvis.R", "pelvis"},
                                                             {"spine03", "spine"},
                                                             {"spine02", "spine"},
                                                             {"spine01", "chest"},
                                                             {"breast.L", "chest"},
                                                             {"breast.R", "chest"},
                                                             {"neck01", "neck"},
                                                             {"neck02", "neck"},
                                                             {"neck03", "neck"},
                                                             {"head", "head"},
                                                             {"clavicle.L", "l_clavicle"},
                                                             {"shoulder01.L", "l_clavicle"},
                                                             {"upperarm01.L", "l_shoulder"},
                                                             {"upperarm02.L", "l_shoulder"},
                                                             {"lowerarm01.L", "l_elbow"},
                                                             {"lowerarm02.L", "l_elbow"},
                                                             {"wrist.L", "l_wrist"},
                                                             {"upperleg01.L", "l_hip"},
                                                             {"upperleg02.L", "l_hip"},
                                                             {"lowerleg01.L", "l_knee"},
                                                             {"lowerleg02.L", "l_knee"},
                                                             {"foot.L", "l_ankle"},
                                                             {"clavicle.R", "r_clavicle"},
                                                             {"shoulder01.R", "r_clavicle"},
                                                             {"upperarm01.R", "r_shoulder"},
                                                             {"upperarm02.R", "r_shoulder"},
                                                             {"lowerarm01.R", "r_elbow"},
                                                             {"lowerarm02.R", "r_elbow"},
                                                             {"wrist.R", "r_wrist"},
                                                             {"upperleg01.R", "r_hip"},
                                                             {"upperleg02.R", "r_hip"},
                                                             {"lowerleg01.R", "r_knee"},
                                                             {"lowerleg02.R", "r_knee"},
                                                             {"foot.R", "r_ankle"}};
  if (bone.rfind("toe", 0) == 0) return s.JointIndex(bone.back() == 'L' ? "l_toe" : "r_toe");
  for (std::string b = bone; !b.empty();) {
    const auto it = kDirect.find(b);
    if (it != kDirect.end()) return s.JointIndex(it->second);
    const auto p = parents.find(b);
    if (p == parents.end()) break;
    b = p->second;
  }
  return -1;
}

MakeHumanImport ImportMakeHuman(const std::filesystem::path& dir, const MakeHumanOptions& o) {
  ThrowIfInvalid(o, "MakeHumanOptions");
  auto log = GetLogger("body");
  const Eigen::Matrix3d M = DefaultWorldFromBvh();
  const ObjData base = ReadObj(dir / "base.obj");
  const int nb = base.mesh.num_vertices();
  const Eigen::Matrix3Xd& V = base.mesh.vertices;  // MakeHuman frame, decimetres
  const double floor_y = V.row(1).minCoeff();
  auto to_world = [&](const Eigen::Vector3d& p_mh) -> Eigen::Vector3d {
    return 0.1 * (M * Eigen::Vector3d(p_mh.x(), p_mh.y() - floor_y, p_mh.z()));
  };

  // Skeleton: joint centres from default.mhskel.
  const std::filesystem::path skel_path = dir / "default.mhskel";
  const nlohmann::json skel = ReadJson(skel_path);
  if (!skel.contains("joints") || !skel.contains("bones")) {
    throw std::runtime_error(fmt::format("{}: expected 'joints' and 'bones'", skel_path.string()));
  }
  auto joint_centre = [&](const std::string& name) -> Eigen::Vector3d {
    if (!skel["joints"].contains(name))
      throw std::runtime_error(fmt::format("{}: joints: '{}' missing", skel_path.string(), name));
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    int n = 0;
    for (const auto& v : skel["joints"][name]) {
      const int i = v.get<int>();
      if (i < 0 || i >= nb)
        throw std::runtime_error(
            fmt::format("{}: joints: '{}' refers to vertex {} (base mesh has {})",
                        skel_path.string(), name, i, nb));
      c += V.col(i);
      ++n;
    }
    if (n == 0)
      throw std::runtime_error(
          fmt::format("{}: joints: '{}' has no vertices", skel_path.string(), name));
    return to_world(c / n);
  };
  auto bone_end = [&](const std::string& bone, const char* end) {
    if (!skel["bones"].contains(bone))
      throw std::runtime_error(fmt::format("{}: bones: '{}' missing", skel_path.string(), bone));
    return joint_centre(skel["bones"][bone][end].get<std::string>());
  };
  const std::map<std::string, std::pair<std::string, const char*>> kPlacement = {
      {"pelvis", {"spine05", "head"}},
      {"spine", {"spine03", "head"}},
      {"chest", {"spine01", "head"}},
      {"neck", {"neck01", "head"}},
      {"head", {"head", "head"}},
      {"head_top", {"head", "tail"}},
      {"l_clavicle", {"clavicle.L", "head"}},
      {"l_shoulder", {"upperarm01.L", "head"}},
      {"l_elbow", {"lowerarm01.L", "head"}},
      {"l_wrist", {"wrist.L", "head"}},
      {"l_hand", {"finger3-3.L", "tail"}},
      {"r_clavicle", {"clavicle.R", "head"}},
      {"r_shoulder", {"upperarm01.R", "head"}},
      {"r_elbow", {"lowerarm01.R", "head"}},
      {"r_wrist", {"wrist.R", "head"}},
      {"r_hand", {"finger3-3.R", "tail"}},
      {"l_hip", {"upperleg01.L", "head"}},
      {"l_knee", {"lowerleg01.L", "head"}},
      {"l_ankle", {"foot.L", "head"}},
      {"l_toe", {"toe3-1.L", "head"}},
      {"l_toe_end", {"toe3-3.L", "tail"}},
      {"r_hip", {"upperleg01.R", "head"}},
      {"r_knee", {"lowerleg01.R", "head"}},
      {"r_ankle", {"foot.R", "head"}},
      {"r_toe", {"toe3-1.R", "head"}},
      {"r_toe_end", {"toe3-3.R", "tail"}}};
  MakeHumanImport out;
  Actor& a = out.actor;
  a.name = "makehuman";
  a.skeleton = Skeleton::Default();
  std::vector<Eigen::Vector3d> joint_pos(a.skeleton.num_joints());
  for (int j = 0; j < a.skeleton.num_joints(); ++j) {
    const auto it = kPlacement.find(a.skeleton.joint(j).name);
    if (it == kPlacement.end())
      throw std::runtime_error("MakeHuman import: no placement for joint " +
                               a.skeleton.joint(j).name);
    joint_pos[j] = bone_end(it->second.first, it->second.second);
  }
  // The root offset is its rest position; the others are relative to the parent.
  a.skeleton.SetOffset(0, joint_pos[0]);
  for (int j = 1; j < a.skeleton.num_joints(); ++j) {
    a.skeleton.SetOffset(j, joint_pos[j] - joint_pos[a.skeleton.joint(j).parent]);
  }

  // Assets first (their delete_verts hide body parts).
  std::vector<bool> deleted(nb, false);
  struct AssetMesh {
    std::string name;
    Mesh mesh;
  };
  std::vector<AssetMesh> assets;
  for (const std::string& asset : o.assets) {
    const std::filesystem::path adir = dir / "assets" / asset;
    const std::string name = std::filesystem::path(asset).filename().string();
    const Mhclo clo = ReadMhclo(adir / (name + ".mhclo"), nb);
    ObjData obj = ReadObj(adir / clo.obj_file);
    if (static_cast<int>(clo.bindings.size()) != obj.mesh.num_vertices()) {
      throw std::runtime_error(fmt::format("{}: {} vertex bindings for {} vertices in {}",
                                           (adir / (name + ".mhclo")).string(), clo.bindings.size(),
                                           obj.mesh.num_vertices(), clo.obj_file));
    }
    Eigen::Vector3d scale;
    for (int k = 0; k < 3; ++k) {
      scale(k) = std::abs(V(k, static_cast<int>(clo.scale[k][0])) -
                          V(k, static_cast<int>(clo.scale[k][1]))) /
                 clo.scale[k][2];
    }
    for (int v = 0; v < obj.mesh.num_vertices(); ++v) {
      const Mhclo::Binding& b = clo.bindings[v];
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int k = 0; k < 3; ++k) p += b.w[k] * V.col(b.v[k]);
      p += b.offset.cwiseProduct(scale);
      obj.mesh.vertices.col(v) = to_world(p);
    }
    for (int d : clo.delete_verts) deleted[d] = true;
    obj.mesh.part_names = {name};
    std::fill(obj.mesh.face_part.begin(), obj.mesh.face_part.end(), 0);
    if (obj.mesh.uvs.cols() == obj.mesh.num_vertices()) obj.mesh.uvs *= UvScale(obj.mesh);
    assets.push_back({asset, obj.mesh});
    log->info("MakeHuman asset {}: {} vertices, {} triangles, {} base vertices hidden", asset,
              obj.mesh.num_vertices(), obj.mesh.num_faces(), clo.delete_verts.size());
  }

  // Body: the `body` group minus hidden vertices.
  Mesh base_world = base.mesh;
  for (int v = 0; v < nb; ++v) base_world.vertices.col(v) = to_world(V.col(v));
  std::vector<bool> keep(base_world.num_faces(), false);
  int body_faces = 0;
  for (int f = 0; f < base_world.num_faces(); ++f) {
    if (base.face_group[f] != "body") continue;
    ++body_faces;
    keep[f] = !deleted[base_world.faces(0, f)] && !deleted[base_world.faces(1, f)] &&
              !deleted[base_world.faces(2, f)];
  }
  if (body_faces == 0)
    throw std::runtime_error(fmt::format("{}: no 'body' group", (dir / "base.obj").string()));
  std::vector<int> old_index;
  {
    std::vector<bool> all_body(base_world.num_faces());
    for (int f = 0; f < base_world.num_faces(); ++f) all_body[f] = base.face_group[f] == "body";
    std::vector<int> unused;
    out.body_surface = Subset(base_world, all_body, &unused);
    out.body_surface.part_names = {"body"};
  }
  Mesh body = Subset(base_world, keep, &old_index);
  if (body.uvs.cols() == body.num_vertices()) body.uvs *= UvScale(body);
  std::fill(body.face_label.begin(), body.face_label.end(), kLabelSkin);
  body.part_names = {"body"};
  a.mesh = body;
  out.base_vertex = old_index;

  // Labels of the assets; the suit splits at the waist (between pelvis and spine).
  const double waist_z = 0.5 * (joint_pos[a.skeleton.JointIndex("pelvis")].z() +
                                joint_pos[a.skeleton.JointIndex("spine")].z());
  for (AssetMesh& am : assets) {
    Mesh& m = am.mesh;
    for (int f = 0; f < m.num_faces(); ++f) {
      const Eigen::Vector3d c = (m.vertices.col(m.faces(0, f)) + m.vertices.col(m.faces(1, f)) +
                                 m.vertices.col(m.faces(2, f))) /
                                3;
      std::uint8_t label = kLabelSkin;
      if (am.name.rfind("clothes/", 0) == 0) {
        label = am.name.find("shoe") != std::string::npos
                    ? kLabelShoes
                    : (c.z() < waist_z ? kLabelTrousers : kLabelShirt);
      } else if (am.name.rfind("hair/", 0) == 0 || am.name.rfind("eyebrows/", 0) == 0) {
        label = kLabelHair;
      }
      m.face_label[f] = label;
    }
    a.mesh.Append(m);
    out.base_vertex.resize(a.mesh.num_vertices(), -1);
  }
  a.mesh.ComputeNormals();
  a.materials = DefaultMaterials();
  if (!o.colors.empty()) ApplyColorOverrides(o.colors, &a.materials);

  // Floor: the lowest point of the dressed actor (the shoe soles) at z = 0.
  const double lowest = a.mesh.vertices.row(2).minCoeff();
  a.mesh.vertices.row(2).array() -= lowest;
  out.body_surface.vertices.row(2).array() -= lowest;
  a.skeleton.SetOffset(0, a.skeleton.joint(0).offset_m - Eigen::Vector3d(0, 0, lowest));
  for (auto& p : joint_pos) p.z() -= lowest;

  // Bone heat over MakeHuman's own bones (finer geometry: jaw, fingers, toes),
  // each owned by one of our joints.
  std::map<std::string, std::string> parents;
  for (const auto& [name, b] : skel["bones"].items()) {
    if (b.contains("parent") && b["parent"].is_string())
      parents[name] = b["parent"].get<std::string>();
  }
  std::vector<BoneSegment> segments;
  for (const auto& [name, b] : skel["bones"].items()) {
    const int owner = MakeHumanBoneToJoint(name, parents, a.skeleton);
    if (owner < 0) continue;
    Eigen::Vector3d h = joint_centre(b["head"].get<std::string>()),
                    t = joint_centre(b["tail"].get<std::string>());
    h.z() -= lowest;
    t.z() -= lowest;
    segments.push_back({owner, h, t});
  }
  a.weights = ComputeBoneHeatWeights(a.mesh, a.skeleton, o.skinning, segments);
  // The SoG models the body volume: fit it to the closed skin surface, then
  // take labels from the dressed mesh (the layer a camera sees).
  {
    Mesh skin = out.body_surface;
    std::fill(skin.face_label.begin(), skin.face_label.end(), kLabelSkin);
    const SkinWeights skin_weights = ComputeBoneHeatWeights(skin, a.skeleton, o.skinning, segments);
    a.sog = FitSogToMesh(skin, skin_weights, a.skeleton, a.materials, o.sog);
    const int moved = PullSogInside(out.body_surface, a.skeleton, &a.sog);
    if (moved > 0) log->info("MakeHuman SoG: {} centres moved inside the skin", moved);
    RelabelSog(a.mesh, a.skeleton.ForwardKinematics(a.skeleton.RestPose()), a.materials, &a.sog);
  }
  // Reduced mesh for fast label maps (pose prior): the parametric body around
  // this skeleton, with the same clothing regions.
  a.low_res_mesh = GenerateBodyMesh(a.skeleton, LowResBodyMeshOptions());
  a.low_res_weights = ComputeBoneHeatWeights(a.low_res_mesh, a.skeleton, o.skinning);
  a.GenerateTextures();

  // Reference weights.
  out.reference_dominant_joint.assign(nb, -1);
  const std::filesystem::path mhw_path = dir / "default_weights.mhw";
  if (std::filesystem::exists(mhw_path)) {
    const nlohmann::json mhw = ReadJson(mhw_path);
    // Sum MakeHuman's bone weights per our joint, then take the largest.
    const int nj = a.skeleton.num_joints();
    std::vector<double> sum(static_cast<size_t>(nb) * nj, 0.0);
    for (const auto& [bone, list] : mhw["weights"].items()) {
      const int j = MakeHumanBoneToJoint(bone, parents, a.skeleton);
      if (j < 0) continue;
      for (const auto& pair : list) {
        const int v = pair[0].get<int>();
        if (v >= 0 && v < nb) sum[static_cast<size_t>(v) * nj + j] += pair[1].get<double>();
      }
    }
    for (int v = 0; v < nb; ++v) {
      double best = 0;
      for (int j = 0; j < nj; ++j) {
        if (sum[static_cast<size_t>(v) * nj + j] > best) {
          best = sum[static_cast<size_t>(v) * nj + j];
          out.reference_dominant_joint[v] = j;
        }
      }
    }
  }
  log->info("MakeHuman actor: {} vertices, {} triangles, {} Gaussians", a.mesh.num_vertices(),
            a.mesh.num_faces(), a.sog.size());
  return out;
}

}  // namespace stagecap
