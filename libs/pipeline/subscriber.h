#pragma once
// SkeletonSubscriber: the receiving end of the skeleton stream (publisher.h),
// used by `stagecap sub` and the tests. Connects a SUB socket to `endpoint`,
// subscribed to `topic` (an actor name; "" = every actor). With
// server_public_key (Z85) it is a CURVE client of a secured publisher (its
// own key pair is generated per connection).
//
// Receive() returns the next message; a header is kept (header()), so frames
// can be decoded against it. A message that does not parse is counted
// (malformed()) and skipped, never fatal. One thread at a time.

#include <memory>
#include <optional>
#include <string>

#include "stagecap.pb.h"

namespace stagecap {

struct SubscriberOptions {
  std::string endpoint = "tcp://127.0.0.1:5555";
  std::string topic;              // "" = all actors
  std::string server_public_key;  // Z85, for CURVE publishers
  int receive_hwm = 1000;
};

class SkeletonSubscriber {
 public:
  // Throws std::runtime_error naming the endpoint when it cannot connect.
  explicit SkeletonSubscriber(const SubscriberOptions& options);
  ~SkeletonSubscriber();

  // Waits up to timeout_ms; nullopt on timeout.
  std::optional<stream::v1::StreamMessage> Receive(int timeout_ms);
  const std::optional<stream::v1::StreamHeader>& header() const { return header_; }
  std::int64_t malformed() const { return malformed_; }

 private:
  struct Socket;
  std::unique_ptr<Socket> socket_;
  std::optional<stream::v1::StreamHeader> header_;
  std::int64_t malformed_ = 0;
};

// A CURVE key pair (Z85), for `stagecap keygen` and tests.
struct CurveKeyPair {
  std::string public_key, secret_key;
};
CurveKeyPair GenerateCurveKeyPair();

}  // namespace stagecap
