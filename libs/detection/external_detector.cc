#include "detection/external_detector.h"

#include <algorithm>
#include <chrono>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <zmq.hpp>

#include "core/logging.h"
#include "core/options.h"

namespace stagecap {

bool ExternalDetectorOptions::Check() const {
  STAGECAP_CHECK_OPTION(!endpoint.empty());
  STAGECAP_CHECK_OPTION_GE(timeout_ms, 0);
  STAGECAP_CHECK_OPTION_GE(max_pending, 1);
  return true;
}

struct ExternalDetector::Socket {
  zmq::context_t context{1};
  zmq::socket_t pull{context, zmq::socket_type::pull};
};

ExternalDetector::ExternalDetector(const ExternalDetectorOptions& options)
    : options_(options), socket_(std::make_unique<Socket>()) {
  ThrowIfInvalid(options_, "ExternalDetectorOptions");
  try {
    socket_->pull.set(zmq::sockopt::linger, 0);
    socket_->pull.bind(options_.endpoint);
  } catch (const zmq::error_t& e) {
    throw DetectorError(
        fmt::format("external detections: cannot bind '{}': {}", options_.endpoint, e.what()));
  }
  GetLogger("detection")->info("external detections: listening on {}", bound_endpoint());
}

ExternalDetector::~ExternalDetector() = default;

std::string ExternalDetector::bound_endpoint() const {
  return socket_->pull.get(zmq::sockopt::last_endpoint);
}

std::pair<int, PoseFrame> ParseExternalDetection(const std::string& payload,
                                                 const std::vector<std::string>& camera_names) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(payload);
  } catch (const nlohmann::json::exception& e) {
    throw std::invalid_argument(std::string("not JSON: ") + e.what());
  }
  if (!j.is_object()) throw std::invalid_argument("not a JSON object");
  int camera = -1;
  const auto cam = j.find("camera");
  if (cam == j.end()) throw std::invalid_argument("missing \"camera\"");
  if (cam->is_number_integer()) {
    const std::int64_t index = cam->get<std::int64_t>();
    if (index < 0) throw std::invalid_argument("negative \"camera\"");
    if (!camera_names.empty() && index >= static_cast<std::int64_t>(camera_names.size())) {
      throw std::invalid_argument(fmt::format("\"camera\" {} out of range ({} cameras)", index,
                                              camera_names.size()));
    }
    if (index > std::numeric_limits<int>::max()) throw std::invalid_argument("\"camera\" too large");
    camera = static_cast<int>(index);
  } else if (cam->is_string()) {
    const std::string name = cam->get<std::string>();
    for (std::size_t i = 0; i < camera_names.size(); ++i) {
      if (camera_names[i] == name) camera = static_cast<int>(i);
    }
    if (camera < 0) throw std::invalid_argument("unknown \"camera\" '" + name + "'");
  } else {
    throw std::invalid_argument("\"camera\" must be an index or a name");
  }
  if (camera < 0) throw std::invalid_argument("negative \"camera\"");
  nlohmann::json line = j;
  line.erase("camera");
  if (!line.contains("timestamp_ns")) line["timestamp_ns"] = 0;
  PoseFrame pose;
  try {
    pose = ParsePoseLine(line.dump(), "message", 1);
  } catch (const std::exception& e) {
    throw std::invalid_argument(e.what());
  }
  return {camera, pose};
}

void ExternalDetector::Accept(const std::string& payload) {
  try {
    auto [camera, pose] = ParseExternalDetection(payload, options_.camera_names);
    if (auto it = last_served_.find(camera); it != last_served_.end() && pose.frame <= it->second) {
      return;  // too late for its frame
    }
    if (static_cast<int>(pending_.size()) >= options_.max_pending) {
      // Full: give up the message furthest ahead (it can be sent again; the
      // ones due next are needed first).
      auto furthest = std::max_element(
          pending_.begin(), pending_.end(),
          [](const auto& a, const auto& b) { return a.first.second < b.first.second; });
      if (furthest->first.second <= pose.frame) return;
      pending_.erase(furthest);
    }
    pending_[{camera, pose.frame}] = FromPoseFrame(pose);
  } catch (const std::invalid_argument& e) {
    ++malformed_;
    GetLogger("detection")->warn("external detections: skipped a message: {}", e.what());
  }
}

JointDetection ExternalDetector::Detect(const DetectionRequest& request) {
  const auto key = std::make_pair(request.camera, request.frame);
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.timeout_ms);
  while (!pending_.count(key)) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    zmq::pollitem_t item{static_cast<void*>(socket_->pull), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, std::chrono::milliseconds(std::max<long>(0, left.count())));
    if (!(item.revents & ZMQ_POLLIN)) break;
    zmq::message_t message;
    while (socket_->pull.recv(message, zmq::recv_flags::dontwait)) Accept(message.to_string());
  }
  JointDetection result;
  if (auto it = pending_.find(key); it != pending_.end()) result = it->second;
  last_served_[request.camera] = std::max(last_served_[request.camera], request.frame);
  // Drop this camera's messages up to and including the request's frame.
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (it->first.first == request.camera && it->first.second <= request.frame) {
      it = pending_.erase(it);
    } else {
      ++it;
    }
  }
  return result;
}

}  // namespace stagecap
