#include "body/skeleton.h"

#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/Geometry>
#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "body/default_skeleton_yaml.h"
#include "core/check.h"

namespace stagecap {
namespace {

constexpr double kDegToRad = M_PI / 180.0;

[[noreturn]] void Fail(const std::string& source, const std::string& where,
                       const std::string& msg) {
  throw std::runtime_error(fmt::format("{}: {}: {}", source, where, msg));
}

Dof ParseDof(const YAML::Node& node, const std::string& source, const std::string& where) {
  Dof dof;
  std::string axis;
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  try {
    if (node.IsScalar()) {
      axis = node.as<std::string>();
    } else if (node.IsSequence() && node.size() == 3) {
      axis = node[0].as<std::string>();
      lo = node[1].as<double>() * kDegToRad;
      hi = node[2].as<double>() * kDegToRad;
    } else {
      Fail(source, where, "expected tx|ty|tz or [axis, min_deg, max_deg]");
    }
  } catch (const YAML::Exception& e) {
    Fail(source, where, fmt::format("expected [axis, min_deg, max_deg]: {}", e.what()));
  }
  if (axis == "tx" || axis == "ty" || axis == "tz") {
    dof.type = axis == "tx" ? DofType::kTx : axis == "ty" ? DofType::kTy : DofType::kTz;
    dof.axis = Eigen::Vector3d::Unit(axis[1] - 'x');
  } else {
    double sign = 1.0;
    std::string a = axis;
    if (!a.empty() && a[0] == '-') {
      sign = -1.0;
      a = a.substr(1);
    }
    if (a != "rx" && a != "ry" && a != "rz") {
      Fail(source, where,
           fmt::format("unknown axis '{}' (expected rx, ry, rz, -rx, -ry, -rz, tx, ty, tz)", axis));
    }
    dof.type = DofType::kRotation;
    dof.axis = sign * Eigen::Vector3d::Unit(a[1] - 'x');
  }
  if (!(lo <= hi))
    Fail(source, where, fmt::format("min {} > max {}", lo / kDegToRad, hi / kDegToRad));
  dof.min = lo;
  dof.max = hi;
  dof.name = axis;
  return dof;
}

std::string AxisName(const Dof& d) {
  if (d.type == DofType::kTx) return "tx";
  if (d.type == DofType::kTy) return "ty";
  if (d.type == DofType::kTz) return "tz";
  for (int i = 0; i < 3; ++i) {
    if (d.axis(i) == 1.0) return std::string("r") + static_cast<char>('x' + i);
    if (d.axis(i) == -1.0) return std::string("-r") + static_cast<char>('x' + i);
  }
  return "r?";
}

}  // namespace

Eigen::Matrix3d AxisAngle(const Eigen::Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis).toRotationMatrix();
}

Skeleton Skeleton::FromYaml(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    Fail(source, fmt::format("line {}", e.mark.line + 1), e.msg);
  }
  if (!root["joints"] || !root["joints"].IsSequence())
    Fail(source, "joints", "expected a list of joints");
  Skeleton s;
  for (size_t i = 0; i < root["joints"].size(); ++i) {
    const YAML::Node& jn = root["joints"][i];
    const std::string where = fmt::format("joints[{}]", i);
    for (const auto& kv : jn) {
      const std::string key = kv.first.as<std::string>();
      if (key != "name" && key != "parent" && key != "offset" && key != "dofs") {
        Fail(source, where, fmt::format("unknown key '{}'", key));
      }
    }
    Joint joint;
    if (!jn["name"]) Fail(source, where, "missing name");
    joint.name = jn["name"].as<std::string>();
    const std::string jwhere = fmt::format("joint '{}'", joint.name);
    if (s.JointIndex(joint.name) >= 0) Fail(source, jwhere, "duplicate joint name");
    if (jn["parent"]) {
      joint.parent = s.JointIndex(jn["parent"].as<std::string>());
      if (joint.parent < 0) {
        Fail(source, jwhere + ".parent",
             fmt::format("unknown parent '{}' (parents must come first)",
                         jn["parent"].as<std::string>()));
      }
    } else if (i != 0) {
      Fail(source, jwhere, "only the first joint may lack a parent");
    }
    if (jn["offset"]) {
      try {
        const auto v = jn["offset"].as<std::vector<double>>();
        if (v.size() != 3) throw std::runtime_error("size");
        joint.offset_m = {v[0], v[1], v[2]};
      } catch (const std::exception&) {
        Fail(source, jwhere + ".offset", "expected [x, y, z] in metres");
      }
    }
    if (jn["dofs"]) {
      if (!jn["dofs"].IsSequence()) Fail(source, jwhere + ".dofs", "expected a list");
      for (size_t d = 0; d < jn["dofs"].size(); ++d) {
        Dof dof = ParseDof(jn["dofs"][d], source, fmt::format("{}.dofs[{}]", jwhere, d));
        if (dof.type != DofType::kRotation && joint.parent >= 0) {
          Fail(source, jwhere, "only the root may have translation DOFs");
        }
        dof.joint = static_cast<int>(s.joints_.size());
        dof.name = joint.name + "." + dof.name;
        joint.dofs.push_back(static_cast<int>(s.dofs_.size()));
        s.dofs_.push_back(dof);
      }
    }
    s.joints_.push_back(joint);
  }
  s.Finalize(source);
  return s;
}

const Skeleton& Skeleton::Default() {
  static const Skeleton skeleton = FromYaml(kDefaultSkeletonYaml, "config/actor/skeleton.yaml");
  return skeleton;
}

void Skeleton::Finalize(const std::string& source) {
  if (joints_.empty()) Fail(source, "joints", "no joints");
  children_.assign(joints_.size(), {});
  chain_dofs_.assign(joints_.size(), {});
  for (int j = 0; j < num_joints(); ++j) {
    const int p = joints_[j].parent;
    if (p >= 0) {
      children_[p].push_back(j);
      chain_dofs_[j] = chain_dofs_[p];
    }
    for (int d : joints_[j].dofs) chain_dofs_[j].push_back(d);
  }
  for (int c = 0; c < kNumCanonicalJoints; ++c) {
    const std::string name(kCanonicalJointNames[c]);
    canonical_[c] = JointIndex(name);
    if (canonical_[c] < 0)
      Fail(source, "joints", fmt::format("canonical joint '{}' is missing", name));
  }
}

std::string Skeleton::ToYaml() const {
  std::string out = "joints:\n";
  for (const Joint& j : joints_) {
    out += fmt::format("  - name: {}\n", j.name);
    if (j.parent >= 0) out += fmt::format("    parent: {}\n", joints_[j.parent].name);
    out +=
        fmt::format("    offset: [{}, {}, {}]\n", j.offset_m.x(), j.offset_m.y(), j.offset_m.z());
    if (!j.dofs.empty()) {
      std::vector<std::string> parts;
      for (int d : j.dofs) {
        const Dof& dof = dofs_[d];
        if (dof.type != DofType::kRotation) {
          parts.push_back(AxisName(dof));
        } else {
          parts.push_back(
              fmt::format("[{}, {}, {}]", AxisName(dof), dof.min / kDegToRad, dof.max / kDegToRad));
        }
      }
      out += fmt::format("    dofs: [{}]\n", fmt::join(parts, ", "));
    }
  }
  return out;
}

int Skeleton::JointIndex(const std::string& name) const {
  for (size_t i = 0; i < joints_.size(); ++i) {
    if (joints_[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

bool Skeleton::IsAncestor(int ancestor, int j) const {
  for (int k = j; k >= 0; k = joints_[k].parent) {
    if (k == ancestor) return true;
  }
  return false;
}

void Skeleton::Scale(double factor) {
  for (Joint& j : joints_) j.offset_m *= factor;
}

Eigen::VectorXd Skeleton::ClampToLimits(const Eigen::VectorXd& dofs) const {
  STAGECAP_CHECK(dofs.size() == num_dofs());
  Eigen::VectorXd out = dofs;
  for (int d = 0; d < num_dofs(); ++d) out(d) = std::clamp(out(d), dofs_[d].min, dofs_[d].max);
  return out;
}

Eigen::Matrix3d Skeleton::LocalRotation(int j, const Eigen::VectorXd& dofs) const {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  for (int d : joints_[j].dofs) {
    if (dofs_[d].type == DofType::kRotation) R = R * AxisAngle(dofs_[d].axis, dofs(d));
  }
  return R;
}

void Skeleton::ForwardKinematics(const Eigen::VectorXd& dofs, SkeletonState* s) const {
  STAGECAP_CHECK_MSG(dofs.size() == num_dofs(), "pose has {} DOFs, skeleton {}", dofs.size(),
                     num_dofs());
  const int n = num_joints();
  s->world_R.resize(n);
  s->world_p.resize(n);
  s->dof_axis.resize(num_dofs());
  s->dof_pivot.resize(num_dofs());
  for (int j = 0; j < n; ++j) {
    const Joint& joint = joints_[j];
    Eigen::Matrix3d R_parent = Eigen::Matrix3d::Identity();
    Eigen::Vector3d p = joint.offset_m;
    if (joint.parent >= 0) {
      R_parent = s->world_R[joint.parent];
      p = s->world_p[joint.parent] + R_parent * joint.offset_m;
    }
    for (int d : joint.dofs) {  // root translations come first in the file but act in world
      if (dofs_[d].type != DofType::kRotation) p += dofs_[d].axis * dofs(d);
    }
    Eigen::Matrix3d R = R_parent;
    for (int d : joint.dofs) {
      const Dof& dof = dofs_[d];
      if (dof.type != DofType::kRotation) {
        s->dof_axis[d] = dof.axis;
        s->dof_pivot[d] = p;
        continue;
      }
      s->dof_axis[d] = R * dof.axis;
      s->dof_pivot[d] = p;
      R = R * AxisAngle(dof.axis, dofs(d));
    }
    s->world_R[j] = R;
    s->world_p[j] = p;
  }
}

std::array<Eigen::Vector3d, kNumCanonicalJoints> Skeleton::CanonicalPositions(
    const SkeletonState& s) const {
  std::array<Eigen::Vector3d, kNumCanonicalJoints> out;
  for (int c = 0; c < kNumCanonicalJoints; ++c) out[c] = s.world_p[canonical_[c]];
  return out;
}

void Skeleton::PointJacobian(const SkeletonState& s, int j, const Eigen::Vector3d& p_world,
                             Eigen::Matrix<double, 3, Eigen::Dynamic>* J) const {
  J->setZero(3, num_dofs());
  for (int d : chain_dofs_[j]) {
    if (dofs_[d].type != DofType::kRotation) {
      J->col(d) = s.dof_axis[d];
    } else {
      J->col(d) = s.dof_axis[d].cross(p_world - s.dof_pivot[d]);
    }
  }
}

}  // namespace stagecap
