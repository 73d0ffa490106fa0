// Benchmark of the service's output stages per published frame, one core,
// printed (never asserted): the smoothing filter (PoseFilter::Push), the
// stream message (MakeSkeletonFrame), the VMC mapping (VmcMapping::Map) and
// one VMC bundle sent over UDP to a loopback port (VmcSender::Send; nobody
// listens, the kernel takes the datagram all the same).
//
//   build/bin/bench_output [--repeat N]
#include <chrono>
#include <functional>
#include <string>

#include <fmt/format.h>

#include "body/skeleton.h"
#include "pipeline/stream_codec.h"
#include "pipeline/vmc.h"
#include "pipeline/vmc_sender.h"
#include "tracking/pose_filter.h"

using namespace stagecap;

namespace {

double TimeUs(int repeat, const std::function<void(int)>& fn) {
  fn(0);  // warm-up
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 1; i <= repeat; ++i) fn(i);
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() /
         repeat;
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 2000;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeat" && i + 1 < argc) {
      repeat = std::stoi(argv[++i]);
    } else {
      fmt::print(stderr, "usage: bench_output [--repeat N]\n");
      return 2;
    }
  }
  const Skeleton& sk = Skeleton::Default();
  auto pose = [&](int i) {
    Eigen::VectorXd d = sk.RestPose();
    for (int k = 0; k < sk.num_dofs(); ++k) {
      const Dof& dof = sk.dofs()[k];
      d(k) = std::clamp(0.3 * std::sin(0.05 * i + k), std::max(dof.min, -1.0),
                        std::min(dof.max, 1.0));
    }
    return d;
  };
  PoseFilter filter(sk);
  const double filter_us = TimeUs(repeat, [&](int i) {
    filter.Push(pose(i), static_cast<TimestampNs>(i) * 33'333'333);
  });
  const double pose_us = TimeUs(repeat, [&](int i) { (void)pose(i); });
  PipelineOutput out;
  out.state = TrackState::kTracking;
  out.views.resize(4);
  out.dofs = pose(1);
  out.canonical = sk.CanonicalPositions(sk.ForwardKinematics(*out.dofs));
  stream::v1::SkeletonFrame frame;
  const double message_us =
      TimeUs(repeat, [&](int) { frame = MakeSkeletonFrame(sk, out); });
  const VmcMapping map(MakeStreamHeader(sk, {}));
  VmcFrame vf;
  const double map_us = TimeUs(repeat, [&](int) { vf = map.Map(frame); });
  VmcOptions vo;
  vo.port = 39599;
  VmcSender sender(vo);
  const double send_us = TimeUs(repeat, [&](int) { sender.Send(vf); });
  fmt::print(
      "output stages per frame ({} skeleton joints, {} DOFs; mean of {}):\n"
      "  smoothing (PoseFilter::Push)        {:8.1f} us\n"
      "  stream message (MakeSkeletonFrame)  {:8.1f} us\n"
      "  VMC mapping (22 bones)              {:8.1f} us\n"
      "  VMC bundle sent (liblo, UDP)        {:8.1f} us  ({} failed)\n",
      sk.num_joints(), sk.num_dofs(), repeat, std::max(0.0, filter_us - pose_us), message_us,
      map_us, send_us, sender.errors());
  return 0;
}
