#include <chrono>
#include <thread>

#include <catch2/catch.hpp>
#include <zmq.h>

#include "body/skeleton_bvh.h"
#include "pipeline/publisher.h"
#include "pipeline/stream_codec.h"
#include "pipeline/subscriber.h"

namespace stagecap {
namespace {

namespace pb = stream::v1;

PipelineOutput SomeOutput(const Skeleton& sk, double t) {
  PipelineOutput out;
  out.frame = 7;
  out.sequence = 9;
  out.timestamp_ns = 233333333;
  out.capture_host_ns = MonotonicNowNs();
  out.state = TrackState::kTracking;
  Eigen::VectorXd d = sk.RestPose();
  for (int i = 0; i < sk.num_dofs(); ++i) {
    const auto& dof = sk.dofs()[i];
    d(i) = std::clamp(0.3 * std::sin(1.7 * i + t), std::max(dof.min, -1.0), std::min(dof.max, 1.0));
  }
  out.dofs = d;
  out.canonical = sk.CanonicalPositions(sk.ForwardKinematics(d));
  for (int k = 0; k < kNumCanonicalJoints; ++k) out.confidence[k] = 0.3 + 0.03 * k;
  out.views.resize(2);
  out.views[1].status = ViewStatus::kLost;
  out.views[0].actor = ActorVisibility::kClipped;
  return out;
}

TEST_CASE("skeleton frames round-trip through protobuf bytes", "[stream]") {
  const Skeleton& sk = Skeleton::Default();
  StreamDescription d;
  d.actor = "alice";
  d.cameras = {"cam_01", "cam_02"};
  const pb::StreamHeader header = MakeStreamHeader(sk, d);
  CHECK(header.joints_size() == sk.num_joints());
  CHECK(header.canonical_joints_size() == kNumCanonicalJoints);
  CHECK(header.canonical_joints(3) == "neck");
  const PipelineOutput out = SomeOutput(sk, 0.4);

  pb::StreamMessage m;
  *m.mutable_frame() = MakeSkeletonFrame(sk, out);
  pb::StreamMessage back;
  REQUIRE(back.ParseFromString(m.SerializeAsString()));
  REQUIRE(back.has_frame());
  const pb::SkeletonFrame& f = back.frame();
  CHECK(f.frame() == 7);
  CHECK(f.views(1).status() == pb::VIEW_STATUS_LOST);
  CHECK(f.views(0).actor() == pb::ACTOR_CLIPPED);
  CHECK(f.views(1).actor() == pb::ACTOR_NO_IMAGE);
  const int wrist = sk.CanonicalIndex(CanonicalJoint::kLWrist);
  CHECK(f.joints(wrist).confidence() ==
        Approx(out.confidence[static_cast<int>(CanonicalJoint::kLWrist)]));
  const PoseFrame p = PoseFrameFromMessage(header, f);
  REQUIRE(p.joints.size() == kNumCanonicalJoints);
  for (int k = 0; k < kNumCanonicalJoints; ++k)
    CHECK((p.joints.at(std::string(JointName(static_cast<CanonicalJoint>(k)))) - out.canonical[k])
              .norm() < 1e-12);
  // Local rotations + rest offsets rebuild the joint positions (what a BVH
  // or an animation tool does with them).
  const MotionHierarchy h = HierarchyFromHeader(header);
  const MotionFrame mf = MotionFrameFromMessage(header, f);
  std::vector<Eigen::Matrix3d> R(h.num_joints());
  std::vector<Eigen::Vector3d> pos(h.num_joints());
  for (int j = 0; j < h.num_joints(); ++j) {
    const Eigen::Matrix3d local = mf.local_rotations[j].toRotationMatrix();
    if (h.parents[j] < 0) {
      R[j] = local;
      pos[j] = mf.root_position_m;
    } else {
      R[j] = R[h.parents[j]] * local;
      pos[j] = pos[h.parents[j]] + R[h.parents[j]] * h.rest_offsets_m[j];
    }
    CHECK((pos[j] - Eigen::Vector3d(f.joints(j).position().x(), f.joints(j).position().y(),
                                    f.joints(j).position().z()))
              .norm() < 1e-9);
  }
  // A frame that does not match the header is refused.
  pb::SkeletonFrame bad = f;
  bad.mutable_joints()->RemoveLast();
  CHECK_THROWS_AS(MotionFrameFromMessage(header, bad), std::invalid_argument);
  // A searching frame has no joints.
  PipelineOutput searching;
  searching.state = TrackState::kSearching;
  CHECK(PoseFrameFromMessage(header, MakeSkeletonFrame(sk, searching)).joints.empty());
}

TEST_CASE("publisher: header first and repeated, frames decoded, subscriber hwm", "[stream]") {
  const Skeleton& sk = Skeleton::Default();
  StreamDescription d;
  d.actor = "bob";
  PublisherOptions o;
  o.endpoint = "tcp://127.0.0.1:*";
  o.header_interval_s = 0.2;
  SkeletonPublisher pub(o, MakeStreamHeader(sk, d));
  SubscriberOptions so;
  so.endpoint = pub.bound_endpoint();
  so.topic = "bob";
  SkeletonSubscriber sub(so);
  // Late joiner: the header is re-sent, so the subscriber learns the skeleton.
  int frames = 0;
  const auto t0 = std::chrono::steady_clock::now();
  while (frames < 5 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(10)) {
    pub.Publish(MakeSkeletonFrame(sk, SomeOutput(sk, frames)));
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    while (auto m = sub.Receive(0)) frames += m->has_frame() && sub.header().has_value();
  }
  REQUIRE(sub.header().has_value());
  CHECK(sub.header()->actor() == "bob");
  CHECK(frames >= 5);
  CHECK(sub.malformed() == 0);
  // Another actor's topic is not delivered.
  SubscriberOptions other = so;
  other.topic = "carol";
  SkeletonSubscriber sub2(other);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  pub.Publish(MakeSkeletonFrame(sk, SomeOutput(sk, 1)));
  CHECK_FALSE(sub2.Receive(200).has_value());
}

TEST_CASE("a subscriber that stops reading does not hold up the publisher", "[stream]") {
  const Skeleton& sk = Skeleton::Default();
  PublisherOptions o;
  o.endpoint = "tcp://127.0.0.1:*";
  o.send_hwm = 10;
  SkeletonPublisher pub(o, MakeStreamHeader(sk, {}));
  SubscriberOptions so;
  so.endpoint = pub.bound_endpoint();
  so.receive_hwm = 10;
  SkeletonSubscriber stalled(so);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const pb::SkeletonFrame f = MakeSkeletonFrame(sk, SomeOutput(sk, 0));
  for (int i = 0; i < 20000; ++i) pub.Publish(f);  // would block forever if PUB waited
  CHECK(pub.published() == 20000);
  int received = 0;
  while (stalled.Receive(100)) ++received;
  // The stalled subscriber only gets what fitted in the queues (both HWMs
  // plus the kernel's socket buffers), far fewer than were sent.
  CHECK(received < 20000);
}

TEST_CASE("non-loopback endpoints require CURVE, a keyed stream needs the server key", "[stream]") {
  const Skeleton& sk = Skeleton::Default();
  PublisherOptions o;
  o.endpoint = "tcp://0.0.0.0:*";
  CHECK_THROWS_WITH(SkeletonPublisher(o, MakeStreamHeader(sk, {})),
                    Catch::Contains("curve_secret_key"));
  if (!zmq_has("curve")) {
    std::cout << "SKIPPED: libzmq without CURVE\n";
    return;
  }
  const CurveKeyPair server = GenerateCurveKeyPair();
  o.curve_secret_key = server.secret_key;
  o.header_interval_s = 0.1;
  SkeletonPublisher pub(o, MakeStreamHeader(sk, {}));
  const std::string port = pub.bound_endpoint().substr(pub.bound_endpoint().rfind(':'));
  SubscriberOptions keyed;
  keyed.endpoint = "tcp://127.0.0.1" + port;
  keyed.server_public_key = server.public_key;
  SkeletonSubscriber good(keyed);
  SubscriberOptions plain = keyed;
  plain.server_public_key.clear();
  SkeletonSubscriber bad(plain);
  bool good_got = false, bad_got = false;
  const auto t0 = std::chrono::steady_clock::now();
  while (!good_got && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5)) {
    pub.PublishHeaderIfDue();
    good_got = good.Receive(50).has_value();
    bad_got = bad_got || bad.Receive(0).has_value();
  }
  CHECK(good_got);
  CHECK_FALSE(bad_got);
}

}  // namespace
}  // namespace stagecap
