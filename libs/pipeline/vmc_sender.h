#pragma once
// VmcSender: VMC frames (vmc.h) as OSC over UDP to one receiver, encoded by
// liblo (LGPL-2.1+, linked dynamically). Each frame is one OSC bundle:
//   /VMC/Ext/Root/Pos  "root" px py pz qx qy qz qw    (origin, identity)
//   /VMC/Ext/Bone/Pos  <bone> px py pz qx qy qz qw    per bone, when tracking
//   /VMC/Ext/OK        1 3 0 <1 tracking | 0 searching> (loaded, calibrated,
//                      normal calibration mode, tracking status: protocol v2.7)
//   /VMC/Ext/T         <time_s>
// Floats are 32-bit (the protocol's), Unity frame and units as in vmc.h.
//
// UDP has no connection: nothing is bound (the source port is the system's
// choice), so a receiver that is not running loses packets without an error;
// a send that the system refuses (no route, ICMP port unreachable) is
// counted and its message kept, never thrown.
// Threading: one thread at a time.

#include <cstdint>
#include <memory>
#include <string>

#include "core/time.h"
#include "pipeline/vmc.h"

namespace stagecap {

struct VmcOptions {
  std::string host = "127.0.0.1";  // the receiver's name or address
  int port = kVmcDefaultPort;      // [1, 65535]
  double rate_hz = 0;              // >= 0: most frames per second sent (0 = every frame)
  bool Check() const;
};

// "HOST:PORT" (or "PORT", host 127.0.0.1; "[v6]:PORT") into options; throws
// std::invalid_argument naming the text.
void ParseVmcDestination(const std::string& text, VmcOptions* options);

class VmcSender {
 public:
  // Resolves the host; throws std::runtime_error naming host:port when it
  // cannot (unknown name, bad port).
  explicit VmcSender(const VmcOptions& options);
  ~VmcSender();
  VmcSender(const VmcSender&) = delete;
  VmcSender& operator=(const VmcSender&) = delete;

  // True when a frame captured at host time now_ns should be sent given
  // rate_hz (and marks it sent); always true with rate_hz 0.
  bool Due(TimestampNs now_ns);
  // Sends one frame's bundle. False when the system refused it (see
  // last_error()); the next send tries again.
  bool Send(const VmcFrame& frame);

  std::int64_t sent() const { return sent_; }
  std::int64_t errors() const { return errors_; }
  const std::string& last_error() const { return last_error_; }
  std::string destination() const;

 private:
  struct Address;
  VmcOptions options_;
  std::unique_ptr<Address> address_;
  TimestampNs last_sent_ns_ = 0;
  bool any_sent_ = false;
  std::int64_t sent_ = 0, errors_ = 0;
  std::string last_error_;
};

}  // namespace stagecap
