#include "pipeline/control.h"

#include <stdexcept>

#include <fmt/format.h>
#include <zmq.hpp>

#include "core/logging.h"
#include "pipeline/publisher.h"

namespace stagecap {

struct ControlServer::Socket {
  zmq::context_t context{1};
  zmq::socket_t rep{context, zmq::socket_type::rep};
};

ControlServer::ControlServer(const ControlOptions& options, Handler handler)
    : handler_(std::move(handler)), socket_(std::make_unique<Socket>()) {
  if (!IsLocalEndpoint(options.endpoint))
    throw std::runtime_error(fmt::format(
        "control.endpoint '{}': the control socket binds to loopback only (tcp://127.0.0.1:PORT)",
        options.endpoint));
  try {
    socket_->rep.set(zmq::sockopt::linger, 0);
    socket_->rep.bind(options.endpoint);
    bound_ = socket_->rep.get(zmq::sockopt::last_endpoint);
  } catch (const zmq::error_t& e) {
    throw std::runtime_error(
        fmt::format("control.endpoint '{}': cannot bind: {}", options.endpoint, e.what()));
  }
  thread_ = std::thread([this] { Run(); });
}

ControlServer::~ControlServer() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

ControlCommand ParseControlCommand(const nlohmann::json& request) {
  if (!request.is_object()) throw std::invalid_argument("request must be a JSON object");
  const auto command = request.find("command");
  if (command == request.end() || !command->is_string())
    throw std::invalid_argument("request has no \"command\" string");
  const std::string& name = command->get_ref<const std::string&>();
  ControlCommand c;
  if (name == "status") {
    c.verb = ControlCommand::Verb::kStatus;
  } else if (name == "reset") {
    c.verb = ControlCommand::Verb::kReset;
  } else if (name == "shutdown") {
    c.verb = ControlCommand::Verb::kShutdown;
  } else if (name == "stop_recording") {
    c.verb = ControlCommand::Verb::kStopRecording;
  } else if (name == "start_recording") {
    c.verb = ControlCommand::Verb::kStartRecording;
    const auto dir = request.find("dir");
    if (dir == request.end() || !dir->is_string() || dir->get_ref<const std::string&>().empty())
      throw std::invalid_argument("start_recording needs \"dir\": a new directory");
    c.dir = dir->get<std::string>();
  } else {
    throw std::invalid_argument(fmt::format(
        "unknown command '{}' (status, start_recording, stop_recording, reset, shutdown)", name));
  }
  return c;
}

std::string ControlServer::HandleText(const std::string& text, const Handler& handler,
                                      bool* error) {
  nlohmann::json reply;
  try {
    nlohmann::json request;
    try {
      request = nlohmann::json::parse(text);
    } catch (const nlohmann::json::exception&) {
      throw std::invalid_argument("request is not JSON");
    }
    if (!request.is_object()) throw std::invalid_argument("request must be a JSON object");
    if (!request.contains("command") || !request["command"].is_string())
      throw std::invalid_argument("request has no \"command\" string");
    reply = handler(request);
    if (!reply.contains("ok")) reply["ok"] = true;
  } catch (const std::exception& e) {
    reply = {{"ok", false}, {"error", e.what()}};
  }
  if (error) *error = !reply.value("ok", false);
  return reply.dump();
}

void ControlServer::Run() {
  auto log = GetLogger("control");
  while (!stop_.load()) {
    zmq::pollitem_t item{static_cast<void*>(socket_->rep), 0, ZMQ_POLLIN, 0};
    try {
      if (zmq::poll(&item, 1, std::chrono::milliseconds(100)) <= 0) continue;
      zmq::message_t request;
      if (!socket_->rep.recv(request, zmq::recv_flags::dontwait)) continue;
      const std::string text = request.to_string();
      // A multi-part request is malformed; read the rest so REP can reply.
      bool multipart = false;
      while (request.more()) {
        if (!socket_->rep.recv(request, zmq::recv_flags::none)) break;
        multipart = true;
      }
      bool error = false;
      const std::string reply =
          HandleText(multipart ? std::string() : text, handler_, &error);  // "" is not JSON
      ++requests_;
      if (error) {
        ++errors_;
        log->warn("control: rejected request: {}", reply);
      }
      socket_->rep.send(zmq::buffer(reply), zmq::send_flags::none);
    } catch (const zmq::error_t& e) {
      log->error("control socket: {}", e.what());
    }
  }
}

nlohmann::json ControlRequest(const std::string& endpoint, const nlohmann::json& request,
                              int timeout_ms) {
  zmq::context_t context{1};
  zmq::socket_t req{context, zmq::socket_type::req};
  req.set(zmq::sockopt::linger, 0);
  req.set(zmq::sockopt::rcvtimeo, timeout_ms);
  req.connect(endpoint);
  const std::string text = request.is_string() ? request.get<std::string>() : request.dump();
  req.send(zmq::buffer(text), zmq::send_flags::none);
  zmq::message_t reply;
  if (!req.recv(reply, zmq::recv_flags::none))
    throw std::runtime_error(fmt::format("{}: no reply within {} ms", endpoint, timeout_ms));
  return nlohmann::json::parse(reply.to_string());
}

}  // namespace stagecap
