#include <chrono>
#include <cmath>
#include <cstring>
#include <random>
#include <thread>

#include <catch2/catch.hpp>
#include <lo/lo.h>

#include "pipeline/stream_codec.h"
#include "pipeline/vmc.h"
#include "pipeline/vmc_sender.h"

namespace stagecap {
namespace {

namespace pb = stream::v1;

// A random pose within the middle of every DOF's range, the root anywhere.
PipelineOutput RandomOutput(const Skeleton& sk, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::VectorXd d = sk.RestPose();
  for (int i = 0; i < sk.num_dofs(); ++i) {
    const Dof& dof = sk.dofs()[i];
    if (dof.type != DofType::kRotation)
      d(i) = 2 * (u(rng) - 0.5);
    else if (dof.max - dof.min > 4 * M_PI)
      d(i) = 2 * M_PI * u(rng);
    else
      d(i) = dof.min + (0.25 + 0.5 * u(rng)) * (dof.max - dof.min);
  }
  PipelineOutput out;
  out.frame = 12;
  out.timestamp_ns = 400'000'000;
  out.state = TrackState::kTracking;
  out.dofs = d;
  out.canonical = sk.CanonicalPositions(sk.ForwardKinematics(d));
  return out;
}

// Forward kinematics in Unity's frame from the VMC bones: world rotation and
// position of every bone, from the mapping's rest vectors (not the sent
// positions) and the sent local rotations.
void UnityFk(const VmcMapping& map, const VmcFrame& f, std::vector<Eigen::Matrix3d>* R,
             std::vector<Eigen::Vector3d>* p) {
  const size_t n = map.bone_names().size();
  R->resize(n);
  p->resize(n);
  for (size_t b = 0; b < n; ++b) {
    const int parent = map.bone_parents()[b];
    const Eigen::Matrix3d local = f.bones[b].rotation.toRotationMatrix();
    if (parent < 0) {
      (*R)[b] = local;
      (*p)[b] = f.bones[b].position;  // Hips: in the studio
    } else {
      (*R)[b] = (*R)[parent] * local;
      (*p)[b] = (*p)[parent] + (*R)[parent] * map.rest_positions()[b];
    }
  }
}

TEST_CASE("VMC bones: local rotations on the rest skeleton reproduce the joints, in Unity's frame") {
  const Skeleton& sk = Skeleton::Default();
  const pb::StreamHeader header = MakeStreamHeader(sk, {});
  const VmcMapping map(header);
  REQUIRE(map.bone_names().size() == 22);
  CHECK(map.bone_names().front() == "Hips");
  CHECK(map.bone_names()[3] == "UpperChest");
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const PipelineOutput out = RandomOutput(sk, rng);
    const pb::SkeletonFrame frame = MakeSkeletonFrame(sk, out);
    const VmcFrame v = map.Map(frame);
    REQUIRE(v.tracking);
    REQUIRE(v.bones.size() == 22);
    CHECK(v.time_s == Approx(0.4));
    std::vector<Eigen::Matrix3d> R;
    std::vector<Eigen::Vector3d> p;
    UnityFk(map, v, &R, &p);
    const SkeletonState s = sk.ForwardKinematics(*out.dofs);
    for (size_t b = 0; b < v.bones.size(); ++b) {
      CHECK(std::abs(v.bones[b].rotation.norm() - 1) < 1e-9);
      if (b > 0) CHECK((v.bones[b].position - map.rest_positions()[b]).norm() < 1e-9);
    }
    // Every mapped stagecap joint lands where the stream has it (mirrored
    // into Unity's frame), and bone frames agree.
    const std::pair<const char*, const char*> pairs[] = {
        {"Hips", "pelvis"},        {"Spine", "spine"},          {"Chest", "chest"},
        {"Neck", "neck"},          {"Head", "head"},            {"LeftShoulder", "l_clavicle"},
        {"LeftUpperArm", "l_shoulder"}, {"LeftLowerArm", "l_elbow"}, {"LeftHand", "l_wrist"},
        {"RightUpperArm", "r_shoulder"}, {"RightHand", "r_wrist"}, {"LeftUpperLeg", "l_hip"},
        {"LeftLowerLeg", "l_knee"}, {"LeftFoot", "l_ankle"},   {"LeftToes", "l_toe"},
        {"RightFoot", "r_ankle"},  {"RightToes", "r_toe"}};
    for (const auto& [bone, joint] : pairs) {
      const auto it = std::find(map.bone_names().begin(), map.bone_names().end(), bone);
      REQUIRE(it != map.bone_names().end());
      const size_t b = it - map.bone_names().begin();
      const int j = sk.JointIndex(joint);
      INFO(bone);
      CHECK((p[b] - UnityFromWorld(s.world_p[j])).norm() < 1e-9);
      CHECK((R[b] - UnityFromWorld(s.world_R[j])).norm() < 1e-9);
    }
  }
}

TEST_CASE("VMC frame: rest is identity, a quarter turn left is -90 deg about Unity's y") {
  const Skeleton& sk = Skeleton::Default();
  const pb::StreamHeader header = MakeStreamHeader(sk, {});
  const VmcMapping map(header);
  PipelineOutput out;
  out.state = TrackState::kTracking;
  out.dofs = sk.RestPose();
  VmcFrame v = map.Map(MakeSkeletonFrame(sk, out));
  for (const VmcBone& b : v.bones) CHECK(b.rotation.angularDistance(Eigen::Quaterniond::Identity()) < 1e-12);
  // Hips at the rest pelvis height, Unity's y up.
  CHECK(v.bones[0].position.y() == Approx(sk.joint(0).offset_m.z()));
  // Arms along Unity's x (the T-pose), the left arm at -x.
  CHECK(map.rest_positions()[8].x() < -0.2);  // LeftLowerArm from LeftUpperArm

  // The root yawing +90 deg about the studio's z (the actor turns to its
  // left, from facing +y to facing -x): in Unity (left-handed, y up) the
  // actor turns from +z to -x, a rotation of -90 deg about +y.
  Eigen::VectorXd d = sk.RestPose();
  for (int i = 0; i < sk.num_dofs(); ++i)
    if (sk.dofs()[i].joint == 0 && sk.dofs()[i].type == DofType::kRotation &&
        sk.dofs()[i].axis.isApprox(Eigen::Vector3d::UnitZ()))
      d(i) = M_PI / 2;
  out.dofs = d;
  v = map.Map(MakeSkeletonFrame(sk, out));
  const Eigen::Quaterniond q = v.bones[0].rotation;
  CHECK(std::abs(q.w()) == Approx(std::sqrt(0.5)));
  CHECK(q.y() / q.w() == Approx(-1.0));
  CHECK(std::abs(q.x()) < 1e-12);
  CHECK(std::abs(q.z()) < 1e-12);
  CHECK((q * Eigen::Vector3d::UnitZ() - Eigen::Vector3d(-1, 0, 0)).norm() < 1e-12);

  // Searching: no bones, not tracking.
  PipelineOutput searching;
  searching.state = TrackState::kSearching;
  const VmcFrame s = map.Map(MakeSkeletonFrame(sk, searching));
  CHECK_FALSE(s.tracking);
  CHECK(s.bones.empty());
}

TEST_CASE("VMC mapping: a skeleton without a mapped joint is refused by name") {
  pb::StreamHeader header = MakeStreamHeader(Skeleton::Default(), {});
  header.set_actor("bob");
  for (auto& j : *header.mutable_joints())
    if (j.name() == "l_clavicle") j.set_name("l_collarbone");
  CHECK_THROWS_WITH(VmcMapping(header), Catch::Contains("l_clavicle") && Catch::Contains("bob"));
  const VmcMapping ok(MakeStreamHeader(Skeleton::Default(), {}));
  pb::SkeletonFrame f;
  f.add_joints();
  CHECK_THROWS_WITH(ok.Map(f), Catch::Contains("1 joints"));
}

TEST_CASE("VMC destinations parse, bad ones and unknown hosts are named") {
  VmcOptions o;
  ParseVmcDestination("studio-pc:39540", &o);
  CHECK(o.host == "studio-pc");
  CHECK(o.port == 39540);
  ParseVmcDestination("9000", &o);
  CHECK(o.host == "127.0.0.1");
  CHECK(o.port == 9000);
  ParseVmcDestination("[::1]:39539", &o);
  CHECK(o.host == "::1");
  for (const char* bad : {"host:0", "host:70000", "host:x", ":39539", "[::1]39539", "host:39539x"})
    CHECK_THROWS_WITH(ParseVmcDestination(bad, &o), Catch::Contains(bad));
  VmcOptions unknown;
  unknown.host = "no-such-host.invalid";
  CHECK_THROWS_WITH(VmcSender(unknown), Catch::Contains("no-such-host.invalid"));
  VmcOptions rate;
  rate.rate_hz = 10;  // 100 ms
  VmcSender s(rate);
  CHECK(s.Due(0));
  CHECK_FALSE(s.Due(50'000'000));
  CHECK(s.Due(95'000'000));  // within a tenth of a period
  CHECK_FALSE(s.Due(150'000'000));
  CHECK(s.Due(200'000'000));
}

struct Received {
  std::vector<std::string> paths, types;
  std::vector<std::vector<float>> floats;
  std::vector<std::vector<int>> ints;
  std::vector<std::string> names;
};

int Collect(const char* path, const char* types, lo_arg** argv, int argc, lo_message, void* user) {
  auto* r = static_cast<Received*>(user);
  r->paths.push_back(path);
  r->types.push_back(types);
  std::vector<float> f;
  std::vector<int> i;
  std::string name;
  // liblo's arguments point into the message, 4-byte aligned as OSC is, but
  // lo_arg is a union with 8-byte members: read them by bytes, not through
  // the union (UBSan: misaligned member access).
  for (int k = 0; k < argc; ++k) {
    const char* bytes = reinterpret_cast<const char*>(argv[k]);
    if (types[k] == 'f') {
      float v;
      std::memcpy(&v, bytes, sizeof v);
      f.push_back(v);
    }
    if (types[k] == 'i') {
      std::int32_t v;
      std::memcpy(&v, bytes, sizeof v);
      i.push_back(v);
    }
    if (types[k] == 's') name = bytes;
  }
  r->floats.push_back(f);
  r->ints.push_back(i);
  r->names.push_back(name);
  return 0;
}

TEST_CASE("VMC sender: one OSC bundle per frame, decoded by an OSC server") {
  Received got;
  lo_server server = lo_server_new_with_proto(nullptr, LO_UDP, nullptr);
  REQUIRE(server);
  lo_server_add_method(server, nullptr, nullptr, Collect, &got);
  VmcOptions o;
  o.port = lo_server_get_port(server);
  VmcSender sender(o);
  const Skeleton& sk = Skeleton::Default();
  const VmcMapping map(MakeStreamHeader(sk, {}));
  std::mt19937_64 rng(9);
  const VmcFrame frame = map.Map(MakeSkeletonFrame(sk, RandomOutput(sk, rng)));
  REQUIRE(sender.Send(frame));
  for (int i = 0; i < 50 && got.paths.size() < frame.bones.size() + 3; ++i)
    lo_server_recv_noblock(server, 20);
  lo_server_free(server);
  REQUIRE(got.paths.size() == frame.bones.size() + 3);
  CHECK(got.paths[0] == "/VMC/Ext/Root/Pos");
  CHECK(got.names[0] == "root");
  for (size_t b = 0; b < frame.bones.size(); ++b) {
    const size_t m = b + 1;
    CHECK(got.paths[m] == "/VMC/Ext/Bone/Pos");
    CHECK(got.types[m] == "sfffffff");
    CHECK(got.names[m] == frame.bones[b].name);
    const VmcBone& bone = frame.bones[b];
    const float want[] = {float(bone.position.x()), float(bone.position.y()),
                          float(bone.position.z()), float(bone.rotation.x()),
                          float(bone.rotation.y()), float(bone.rotation.z()),
                          float(bone.rotation.w())};
    for (int k = 0; k < 7; ++k) CHECK(got.floats[m][k] == want[k]);
  }
  const size_t ok = frame.bones.size() + 1;
  CHECK(got.paths[ok] == "/VMC/Ext/OK");
  CHECK(got.ints[ok] == std::vector<int>{1, 3, 0, 1});
  CHECK(got.paths[ok + 1] == "/VMC/Ext/T");
  CHECK(got.floats[ok + 1][0] == Approx(0.4));
  CHECK(sender.sent() == 1);
  CHECK(sender.errors() == 0);
}

}  // namespace
}  // namespace stagecap
