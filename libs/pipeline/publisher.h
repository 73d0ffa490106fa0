#pragma once
// SkeletonPublisher: the skeleton stream on a ZeroMQ PUB socket
// (proto/stagecap.proto for the message layout and topics).
//
// Never slows the pipeline: PUB drops messages for a subscriber whose queue
// holds send_hwm messages (ZeroMQ's high-water mark), and sends never block.
// The header goes out at start, to every new subscriber as soon as its
// subscription arrives (the socket is an XPUB, which reports them), and every
// header_interval_s (checked on each Publish, and by PublishHeaderIfDue for
// idle periods).
//
// Security: binding to anything but loopback (tcp://127.0.0.1, localhost,
// ipc://, inproc://) requires CURVE: curve_secret_key (Z85, 40 characters,
// `stagecap keygen` prints a pair) makes the socket a CURVE server, and
// subscribers need its public key. Without it, the constructor throws
// std::invalid_argument naming the endpoint.
//
// Threading: one thread at a time (the socket is not thread-safe).

#include <memory>
#include <string>

#include "pipeline/stream_codec.h"

namespace stagecap {

struct PublisherOptions {
  std::string endpoint = "tcp://127.0.0.1:5555";
  int send_hwm = 100;              // >= 1 messages queued per subscriber
  double header_interval_s = 1.0;  // > 0
  std::string curve_secret_key;    // Z85; required for non-local endpoints
  bool Check() const;
};

// True for endpoints only this machine can reach.
bool IsLocalEndpoint(const std::string& endpoint);

class SkeletonPublisher {
 public:
  // Binds; throws std::runtime_error naming the endpoint when it cannot.
  SkeletonPublisher(const PublisherOptions& options, stream::v1::StreamHeader header);
  ~SkeletonPublisher();
  SkeletonPublisher(const SkeletonPublisher&) = delete;
  SkeletonPublisher& operator=(const SkeletonPublisher&) = delete;

  // Stamps publish_host_ns and latency_ms, then sends.
  void Publish(stream::v1::SkeletonFrame frame);
  void PublishHeaderIfDue();
  std::string bound_endpoint() const;
  std::int64_t published() const { return published_; }

 private:
  void SendHeader();
  void Send(const stream::v1::StreamMessage& message);
  struct Socket;
  PublisherOptions options_;
  stream::v1::StreamHeader header_;
  std::unique_ptr<Socket> socket_;
  TimestampNs last_header_ns_ = 0;
  std::int64_t published_ = 0;
  std::int64_t subscriptions_ = 0;
};

}  // namespace stagecap
