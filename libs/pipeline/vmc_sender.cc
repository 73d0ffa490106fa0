#include "pipeline/vmc_sender.h"

#include <netdb.h>
#include <sys/socket.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

#include <fmt/format.h>
#include <lo/lo.h>

#include "core/options.h"

namespace stagecap {

bool VmcOptions::Check() const {
  STAGECAP_CHECK_OPTION_GE(port, 1);
  STAGECAP_CHECK_OPTION_LE(port, 65535);
  STAGECAP_CHECK_OPTION_GE(rate_hz, 0.0);
  return true;
}

void ParseVmcDestination(const std::string& text, VmcOptions* options) {
  std::string host = "127.0.0.1", port = text;
  if (!text.empty() && text.front() == '[') {
    const size_t close = text.find(']');
    if (close == std::string::npos || close + 1 >= text.size() || text[close + 1] != ':')
      throw std::invalid_argument(fmt::format("VMC destination '{}': expected [ADDRESS]:PORT", text));
    host = text.substr(1, close - 1);
    port = text.substr(close + 2);
  } else if (const size_t colon = text.rfind(':'); colon != std::string::npos) {
    host = text.substr(0, colon);
    port = text.substr(colon + 1);
  }
  int p = 0;
  try {
    size_t used = 0;
    p = std::stoi(port, &used);
    if (used != port.size()) p = 0;
  } catch (const std::exception&) {
    p = 0;
  }
  if (host.empty() || p < 1 || p > 65535)
    throw std::invalid_argument(
        fmt::format("VMC destination '{}': expected HOST:PORT with a port in 1..65535", text));
  options->host = host;
  options->port = p;
}

struct VmcSender::Address {
  lo_address address = nullptr;
  ~Address() {
    if (address) lo_address_free(address);
  }
};

VmcSender::VmcSender(const VmcOptions& options)
    : options_(options), address_(std::make_unique<Address>()) {
  if (!options_.Check())
    throw std::runtime_error(fmt::format("VMC output {}: {}", destination(),
                                         internal::LastOptionFailure()));
  // Resolve now, so that an unknown host is an error at start and not a
  // silent loss on every frame (liblo would resolve on the first send).
  addrinfo hints{};
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(options_.port);
  const int rc = getaddrinfo(options_.host.c_str(), port.c_str(), &hints, &found);
  if (rc != 0)
    throw std::runtime_error(
        fmt::format("VMC output {}: cannot resolve '{}': {}", destination(), options_.host,
                    gai_strerror(rc)));
  freeaddrinfo(found);
  address_->address = lo_address_new(options_.host.c_str(), port.c_str());
  if (!address_->address)
    throw std::runtime_error(fmt::format("VMC output {}: liblo cannot use it", destination()));
}

VmcSender::~VmcSender() = default;

std::string VmcSender::destination() const {
  return options_.host.find(':') != std::string::npos
             ? fmt::format("[{}]:{}", options_.host, options_.port)
             : fmt::format("{}:{}", options_.host, options_.port);
}

bool VmcSender::Due(TimestampNs now_ns) {
  if (options_.rate_hz <= 0) return true;
  const TimestampNs period_ns = static_cast<TimestampNs>(1e9 / options_.rate_hz);
  // Up to a tenth of a period early still counts, so that 30 fps frames
  // jittering around 33 ms all go out at rate_hz 30.
  if (any_sent_ && now_ns - last_sent_ns_ < period_ns - period_ns / 10) return false;
  any_sent_ = true;
  last_sent_ns_ = now_ns;
  return true;
}

namespace {

lo_message PositionMessage(const char* name, const Eigen::Vector3d& p,
                           const Eigen::Quaterniond& q) {
  lo_message m = lo_message_new();
  lo_message_add_string(m, name);
  lo_message_add_float(m, static_cast<float>(p.x()));
  lo_message_add_float(m, static_cast<float>(p.y()));
  lo_message_add_float(m, static_cast<float>(p.z()));
  lo_message_add_float(m, static_cast<float>(q.x()));
  lo_message_add_float(m, static_cast<float>(q.y()));
  lo_message_add_float(m, static_cast<float>(q.z()));
  lo_message_add_float(m, static_cast<float>(q.w()));
  return m;
}

}  // namespace

bool VmcSender::Send(const VmcFrame& frame) {
  lo_bundle bundle = lo_bundle_new(LO_TT_IMMEDIATE);
  lo_bundle_add_message(bundle, "/VMC/Ext/Root/Pos",
                        PositionMessage("root", Eigen::Vector3d::Zero(),
                                        Eigen::Quaterniond::Identity()));
  for (const VmcBone& b : frame.bones)
    lo_bundle_add_message(bundle, "/VMC/Ext/Bone/Pos",
                          PositionMessage(b.name.c_str(), b.position, b.rotation));
  lo_message ok = lo_message_new();
  lo_message_add_int32(ok, 1);                       // loaded
  lo_message_add_int32(ok, 3);                       // calibration state: calibrated
  lo_message_add_int32(ok, 0);                       // calibration mode: normal
  lo_message_add_int32(ok, frame.tracking ? 1 : 0);  // tracking status
  lo_bundle_add_message(bundle, "/VMC/Ext/OK", ok);
  lo_message t = lo_message_new();
  lo_message_add_float(t, static_cast<float>(frame.time_s));
  lo_bundle_add_message(bundle, "/VMC/Ext/T", t);
  const int rc = lo_send_bundle(address_->address, bundle);
  lo_bundle_free_recursive(bundle);
  if (rc < 0) {
    ++errors_;
    const char* why = lo_address_errstr(address_->address);
    last_error_ = fmt::format("VMC output {}: send failed: {}", destination(),
                              why && *why ? why : std::strerror(lo_address_errno(address_->address)));
    return false;
  }
  ++sent_;
  return true;
}

}  // namespace stagecap
