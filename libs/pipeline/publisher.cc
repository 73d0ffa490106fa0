#include "pipeline/publisher.h"

#include <stdexcept>

#include <fmt/format.h>
#include <zmq.hpp>

#include "core/time.h"

namespace stagecap {

bool PublisherOptions::Check() const { return send_hwm >= 1 && header_interval_s > 0; }

bool IsLocalEndpoint(const std::string& e) {
  return e.rfind("ipc://", 0) == 0 || e.rfind("inproc://", 0) == 0 ||
         e.rfind("tcp://127.", 0) == 0 || e.rfind("tcp://localhost:", 0) == 0 ||
         e.rfind("tcp://[::1]:", 0) == 0 || e.rfind("tcp://lo:", 0) == 0;
}

struct SkeletonPublisher::Socket {
  zmq::context_t context{1};
  // XPUB: a PUB that also reports subscriptions, so a new subscriber gets
  // the header at once instead of waiting for the next periodic one.
  zmq::socket_t pub{context, zmq::socket_type::xpub};
};

SkeletonPublisher::SkeletonPublisher(const PublisherOptions& options,
                                     stream::v1::StreamHeader header)
    : options_(options), header_(std::move(header)), socket_(std::make_unique<Socket>()) {
  if (!options_.Check())
    throw std::invalid_argument(
        fmt::format("publish: send_hwm must be >= 1 and "
                    "header_interval_s > 0"));
  if (!IsLocalEndpoint(options_.endpoint) && options_.curve_secret_key.empty())
    throw std::invalid_argument(fmt::format(
        "publish.endpoint '{}' is not a loopback address: set publish.curve_secret_key (CURVE, "
        "see `stagecap keygen`) or bind to tcp://127.0.0.1",
        options_.endpoint));
  try {
    socket_->pub.set(zmq::sockopt::sndhwm, options_.send_hwm);
    socket_->pub.set(zmq::sockopt::linger, 200);
    socket_->pub.set(zmq::sockopt::xpub_verbose, 1);  // every subscription, not only the first
    if (!options_.curve_secret_key.empty()) {
      if (options_.curve_secret_key.size() != 40)
        throw std::invalid_argument("publish.curve_secret_key: expected 40 Z85 characters");
      if (!zmq_has("curve")) throw std::runtime_error("this libzmq was built without CURVE");
      socket_->pub.set(zmq::sockopt::curve_server, 1);
      socket_->pub.set(zmq::sockopt::curve_secretkey, options_.curve_secret_key);
    }
    socket_->pub.bind(options_.endpoint);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(
        fmt::format("publish.endpoint '{}': cannot bind: {}", options_.endpoint, e.what()));
  }
  SendHeader();
}

SkeletonPublisher::~SkeletonPublisher() = default;

std::string SkeletonPublisher::bound_endpoint() const {
  return socket_->pub.get(zmq::sockopt::last_endpoint);
}

void SkeletonPublisher::Send(const stream::v1::StreamMessage& message) {
  const std::string payload = message.SerializeAsString();
  const std::string& topic = header_.actor();
  // PUB never blocks: at the high-water mark ZeroMQ drops for that subscriber.
  socket_->pub.send(zmq::buffer(topic), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
  socket_->pub.send(zmq::buffer(payload), zmq::send_flags::dontwait);
}

void SkeletonPublisher::SendHeader() {
  stream::v1::StreamMessage m;
  *m.mutable_header() = header_;
  Send(m);
  last_header_ns_ = MonotonicNowNs();
}

void SkeletonPublisher::PublishHeaderIfDue() {
  bool subscribed = false;
  zmq::message_t m;
  while (socket_->pub.recv(m, zmq::recv_flags::dontwait)) {
    if (m.size() > 0 && static_cast<const unsigned char*>(m.data())[0] == 1) subscribed = true;
    ++subscriptions_;
  }
  if (subscribed || MonotonicNowNs() - last_header_ns_ >= SecondsToNs(options_.header_interval_s))
    SendHeader();
}

void SkeletonPublisher::Publish(stream::v1::SkeletonFrame frame) {
  PublishHeaderIfDue();
  const TimestampNs now = MonotonicNowNs();
  frame.set_publish_host_ns(now);
  if (frame.capture_host_ns() > 0) frame.set_latency_ms((now - frame.capture_host_ns()) * 1e-6);
  stream::v1::StreamMessage m;
  *m.mutable_frame() = std::move(frame);
  Send(m);
  ++published_;
}

}  // namespace stagecap
