#pragma once
// ControlServer: stagecapd's control socket, ZeroMQ REP on a loopback
// endpoint (default tcp://127.0.0.1:5556), on its own thread.
//
// Requests and replies are single-frame JSON objects:
//   {"command": "status"}                          -> {"ok": true, "status": {...}}
//   {"command": "start_recording", "dir": "PATH"}  -> {"ok": true, "dir": "PATH"}
//   {"command": "stop_recording"}                  -> {"ok": true, "frames": N}
//   {"command": "reset"}                           -> {"ok": true}  (re-initialise tracking)
//   {"command": "shutdown"}                        -> {"ok": true}  (as SIGTERM)
// Anything else — not JSON, not an object, no "command", an unknown command,
// a missing argument — gets {"ok": false, "error": "<what is wrong>"}; the
// server never dies of a request. The handler runs on the control thread
// and must be thread-safe with respect to the rest of the service.

#include <atomic>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

namespace stagecap {

// One request of the protocol above, validated.
struct ControlCommand {
  enum class Verb { kStatus, kStartRecording, kStopRecording, kReset, kShutdown };
  Verb verb = Verb::kStatus;
  std::string dir;  // start_recording: the new session directory (non-empty)
};
// Throws std::invalid_argument naming the field ("command", "dir") when the
// request is not one of the commands above with the arguments it needs.
ControlCommand ParseControlCommand(const nlohmann::json& request);

struct ControlOptions {
  std::string endpoint = "tcp://127.0.0.1:5556";  // loopback only; "" disables control
};

class ControlServer {
 public:
  // handler(request) -> reply; may throw std::invalid_argument /
  // std::runtime_error, which become {"ok": false, "error": what()}.
  using Handler = std::function<nlohmann::json(const nlohmann::json& request)>;
  // Binds; throws std::runtime_error naming the endpoint (not loopback,
  // in use).
  ControlServer(const ControlOptions& options, Handler handler);
  ~ControlServer();  // stops the thread
  std::string bound_endpoint() const { return bound_; }
  std::int64_t requests() const { return requests_.load(); }
  std::int64_t errors() const { return errors_.load(); }

  // One request -> reply, exactly as the socket does it (for tests).
  static std::string HandleText(const std::string& request, const Handler& handler,
                                bool* error = nullptr);

 private:
  void Run();
  struct Socket;
  Handler handler_;
  std::unique_ptr<Socket> socket_;
  std::string bound_;
  std::atomic<bool> stop_{false};
  std::atomic<std::int64_t> requests_{0}, errors_{0};
  std::thread thread_;
};

// A blocking request from a REQ socket (for `stagecap ctl` and tests);
// throws std::runtime_error when no reply arrives within timeout_ms.
nlohmann::json ControlRequest(const std::string& endpoint, const nlohmann::json& request,
                              int timeout_ms = 2000);

}  // namespace stagecap
