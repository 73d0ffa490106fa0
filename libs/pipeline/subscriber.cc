#include "pipeline/subscriber.h"

#include <stdexcept>

#include <fmt/format.h>
#include <zmq.hpp>

namespace stagecap {

struct SkeletonSubscriber::Socket {
  zmq::context_t context{1};
  zmq::socket_t sub{context, zmq::socket_type::sub};
};

CurveKeyPair GenerateCurveKeyPair() {
  char pub[41] = {0}, sec[41] = {0};
  if (zmq_curve_keypair(pub, sec) != 0)
    throw std::runtime_error("cannot generate a CURVE key pair (libzmq without CURVE)");
  return {pub, sec};
}

SkeletonSubscriber::SkeletonSubscriber(const SubscriberOptions& o)
    : socket_(std::make_unique<Socket>()) {
  try {
    socket_->sub.set(zmq::sockopt::rcvhwm, o.receive_hwm);
    socket_->sub.set(zmq::sockopt::linger, 0);
    if (!o.server_public_key.empty()) {
      const CurveKeyPair mine = GenerateCurveKeyPair();
      socket_->sub.set(zmq::sockopt::curve_serverkey, o.server_public_key);
      socket_->sub.set(zmq::sockopt::curve_publickey, mine.public_key);
      socket_->sub.set(zmq::sockopt::curve_secretkey, mine.secret_key);
    }
    socket_->sub.set(zmq::sockopt::subscribe, o.topic);
    socket_->sub.connect(o.endpoint);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(fmt::format("endpoint '{}': {}", o.endpoint, e.what()));
  }
}

SkeletonSubscriber::~SkeletonSubscriber() = default;

std::optional<stream::v1::StreamMessage> SkeletonSubscriber::Receive(int timeout_ms) {
  zmq::pollitem_t item{static_cast<void*>(socket_->sub), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms)) <= 0) return std::nullopt;
  zmq::message_t topic, payload;
  if (!socket_->sub.recv(topic, zmq::recv_flags::dontwait)) return std::nullopt;
  if (!topic.more() || !socket_->sub.recv(payload, zmq::recv_flags::dontwait)) {
    ++malformed_;
    return std::nullopt;
  }
  if (payload.more()) {  // not ours: drain the extra parts
    zmq::message_t extra;
    while (socket_->sub.recv(extra, zmq::recv_flags::dontwait) && extra.more()) {
    }
    ++malformed_;
    return std::nullopt;
  }
  stream::v1::StreamMessage m;
  if (!m.ParseFromArray(payload.data(), static_cast<int>(payload.size()))) {
    ++malformed_;
    return std::nullopt;
  }
  if (m.has_header()) header_ = m.header();
  return m;
}

}  // namespace stagecap
