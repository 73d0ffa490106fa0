// Fuzz harness: the node link's messages (pipeline/node_link.h,
// proto/stagecap_node.proto) as a fusion node and a capture node take them
// off the network. Input: one byte choosing the receiver and, for the fusion
// node, the sender's routing id (bit 0: fusion / capture; bits 1-2: "a",
// "b", "zed", ""), then the message's bytes. The fusion node knows nodes a
// (cam_0, cam_1) and b (cam_2) and has accepted a; nothing it receives may
// crash it or throw out of the link.
#include <google/protobuf/stubs/logging.h>

#include "core/logging.h"
#include "fuzz_support.h"
#include "pipeline/node_link.h"
#include "stagecap_node.pb.h"

using namespace stagecap;

namespace {

struct Links {
  NodesConfig nodes;
  std::vector<std::string> cameras = {"cam_0", "cam_1", "cam_2"};
  std::unique_ptr<FusionLink> fusion;
  std::unique_ptr<CaptureLink> capture;
  Links() {
    google::protobuf::SetLogHandler(nullptr);  // invalid UTF-8 strings: noise here
    SetLogLevel(spdlog::level::off);
    nodes.endpoint = "inproc://fuzz_node_fusion";
    nodes.segment_timeout_ms = 1;
    nodes.capture = {{"a", {"cam_0", "cam_1"}, 8}, {"b", {"cam_2"}, 8}};
    fusion = std::make_unique<FusionLink>(nodes, cameras);
    for (int c = 0; c < 3; ++c) fusion->SetFrameHandler(c, [](const RemoteViewFrame&) {});
    fusion->StartDelivery();
    node::v1::NodeMessage hello;
    hello.set_protocol_version(kNodeProtocolVersion);
    hello.set_node("a");
    hello.mutable_hello()->set_protocol_version(kNodeProtocolVersion);
    hello.mutable_hello()->add_cameras("cam_0");
    hello.mutable_hello()->add_cameras("cam_1");
    const std::string bytes = hello.SerializeAsString();
    fusion->HandleMessage("a", bytes.data(), bytes.size());
    NodesConfig elsewhere = nodes;
    elsewhere.endpoint = "inproc://fuzz_node_nowhere";  // its own messages go nowhere
    CaptureLink::Handlers h;
    h.segment = [](const SegmentationRequest&, const std::vector<std::pair<int, std::int64_t>>&,
                   std::uint64_t) {};
    capture = std::make_unique<CaptureLink>(elsewhere, nodes.capture[0], cameras, h);
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static Links links;
  if (size < 1) return 0;
  static const char* kSenders[] = {"a", "b", "zed", ""};
  if (data[0] & 1) {
    links.capture->HandleMessage(data + 1, size - 1);
  } else {
    links.fusion->HandleMessage(kSenders[(data[0] >> 1) & 3], data + 1, size - 1);
  }
  return 0;
}
