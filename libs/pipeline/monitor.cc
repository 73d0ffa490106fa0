#include "pipeline/monitor.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <ctime>
#include <deque>
#include <mutex>
#include <regex>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>
#include <httplib.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/logging.h"
#include "core/options.h"
#include "core/time.h"
#include "monitor_page.h"

namespace stagecap {

namespace pb = stream::v1;

bool MonitorOptions::Check() const {
  STAGECAP_CHECK_OPTION_GT(thumbnail_fps, 0.0);
  STAGECAP_CHECK_OPTION_GE(thumbnail_width, 16);
  STAGECAP_CHECK_OPTION_GE(jpeg_quality, 10);
  STAGECAP_CHECK_OPTION_LE(jpeg_quality, 100);
  STAGECAP_CHECK_OPTION_GT(frame_rate_hz, 0.0);
  return true;
}

namespace {

// "HOST:PORT" -> host, port; throws std::invalid_argument naming the text.
std::pair<std::string, int> SplitListen(const std::string& listen) {
  const size_t colon = listen.rfind(':');
  if (colon == std::string::npos || colon == 0)
    throw std::invalid_argument(fmt::format("monitor.listen '{}': expected HOST:PORT", listen));
  std::string host = listen.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
  int port = -1;
  try {
    size_t used = 0;
    port = std::stoi(listen.substr(colon + 1), &used);
    if (used != listen.size() - colon - 1) port = -1;
  } catch (const std::exception&) {
    port = -1;
  }
  if (port < 0 || port > 65535)
    throw std::invalid_argument(
        fmt::format("monitor.listen '{}': expected a port in 0..65535", listen));
  return {host, port};
}

bool SameSecret(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

double Round(double v, double unit) { return std::round(v / unit) * unit; }

nlohmann::json Vec(const pb::Vec3& v) {
  return {Round(v.x(), 1e-4), Round(v.y(), 1e-4), Round(v.z(), 1e-4)};
}

// Material label -> BGRA overlay colour (background transparent).
cv::Vec4b LabelColour(std::uint8_t label) {
  static const cv::Vec4b kPalette[] = {
      {0, 0, 0, 0},       {80, 120, 230, 150}, {40, 200, 230, 150}, {230, 120, 40, 150},
      {60, 200, 60, 150}, {200, 60, 200, 150}, {200, 200, 60, 150}, {60, 60, 200, 150}};
  return label == 0 ? kPalette[0] : kPalette[1 + (label - 1) % 7];
}

const char* ViewStatusText(pb::ViewStatus s) {
  switch (s) {
    case pb::VIEW_STATUS_PRESENT:
      return "present";
    case pb::VIEW_STATUS_MISSING:
      return "missing";
    case pb::VIEW_STATUS_LOST:
      return "lost";
    default:
      return "unknown";
  }
}

std::string Event(const char* name, const nlohmann::json& data) {
  return fmt::format("event: {}\ndata: {}\n\n", name, data.dump());
}

}  // namespace

bool IsLoopbackListen(const std::string& listen) {
  const std::string host = SplitListen(listen).first;
  return host == "127.0.0.1" || host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

struct MonitorServer::Impl {
  MonitorOptions options;
  nlohmann::json header;  // the "header" event's data
  std::vector<Camera> cameras;
  ControlHandler control;
  StatusProvider status;
  std::shared_ptr<spdlog::logger> log = GetLogger("monitor");
  httplib::Server server;
  std::thread server_thread, encoder_thread;
  int port = 0;

  mutable std::mutex mutex;
  std::condition_variable changed;
  bool stopping = false;
  std::string frame_event;  // the newest "frame" event
  std::int64_t frame_seq = 0;
  TimestampNs last_frame_event_ns = 0;
  std::vector<cv::Mat> pending_images, pending_labels;  // thumbnails to encode
  nlohmann::json pending_detections, thumb_detections;  // their frame's 2D joints, per view
  std::int64_t pending_frame = 0, thumb_frame = 0;
  bool pending = false;
  std::vector<std::string> jpeg, png;  // per view, the newest encoded
  std::int64_t thumb_seq = 0;

  // Every published frame of the last 5 s: host time and latency (mutex).
  std::deque<std::pair<TimestampNs, double>> recent;

  std::atomic<int> clients{0};
  std::atomic<std::int64_t> bytes{0}, encoded{0};
  std::atomic<TimestampNs> last_thumbnail_ns{0};

  bool Authorised(const httplib::Request& req) const {
    if (options.token.empty()) return true;
    const std::string auth = req.get_header_value("Authorization");
    if (auth.rfind("Bearer ", 0) == 0 && SameSecret(auth.substr(7), options.token)) return true;
    return req.has_param("token") && SameSecret(req.get_param_value("token"), options.token);
  }

  void Encode() {
    while (true) {
      std::vector<cv::Mat> images, labels;
      nlohmann::json detections;
      std::int64_t frame = 0;
      {
        std::unique_lock<std::mutex> lock(mutex);
        changed.wait(lock, [&] { return stopping || pending; });
        if (stopping) return;
        images.swap(pending_images);
        labels.swap(pending_labels);
        detections = std::move(pending_detections);
        frame = pending_frame;
        pending = false;
      }
      std::vector<std::string> j(images.size()), p(images.size());
      for (size_t v = 0; v < images.size(); ++v) {
        if (images[v].empty()) continue;
        std::vector<unsigned char> buf;
        cv::imencode(".jpg", images[v], buf, {cv::IMWRITE_JPEG_QUALITY, options.jpeg_quality});
        j[v].assign(buf.begin(), buf.end());
        if (v < labels.size() && !labels[v].empty()) {
          cv::Mat rgba(labels[v].size(), CV_8UC4);
          for (int y = 0; y < rgba.rows; ++y)
            for (int x = 0; x < rgba.cols; ++x)
              rgba.at<cv::Vec4b>(y, x) = LabelColour(labels[v].at<std::uint8_t>(y, x));
          buf.clear();
          cv::imencode(".png", rgba, buf);
          p[v].assign(buf.begin(), buf.end());
        }
      }
      std::lock_guard<std::mutex> lock(mutex);
      jpeg.resize(std::max(jpeg.size(), j.size()));
      png.resize(std::max(png.size(), p.size()));
      for (size_t v = 0; v < j.size(); ++v) {
        // A view without an image in this frameset (missing, late) keeps its
        // last thumbnail and labels together: a page told that view v has
        // labels must still find them when it asks.
        if (j[v].empty()) continue;
        jpeg[v] = std::move(j[v]);
        png[v] = std::move(p[v]);  // empty: no labels with this image (not the full method)
      }
      thumb_detections = std::move(detections);
      thumb_frame = frame;
      ++thumb_seq;
      ++encoded;
      changed.notify_all();
    }
  }

  // One /events connection: the header, then whatever is newer than what
  // this client has, or a status event each second.
  struct Client {
    bool sent_header = false;
    std::int64_t frame_seq = 0, thumb_seq = 0;
    TimestampNs last_status_ns = 0;
  };

  bool Stream(Client& c, httplib::DataSink& sink) {
    std::string out;
    if (!c.sent_header) {
      out += Event("header", header);
      c.sent_header = true;
    }
    {
      std::unique_lock<std::mutex> lock(mutex);
      changed.wait_for(lock, std::chrono::milliseconds(500), [&] {
        return stopping || frame_seq != c.frame_seq || thumb_seq != c.thumb_seq;
      });
      if (stopping) return false;
      if (frame_seq != c.frame_seq) {
        out += frame_event;
        c.frame_seq = frame_seq;
      }
      if (thumb_seq != c.thumb_seq) {
        nlohmann::json t = {{"seq", thumb_seq},
                            {"frame", thumb_frame},
                            {"detections", thumb_detections},
                            {"labels", nlohmann::json::array()}};
        for (const std::string& p : png) t["labels"].push_back(!p.empty());
        out += Event("thumbs", t);
        c.thumb_seq = thumb_seq;
      }
    }
    const TimestampNs now = MonotonicNowNs();
    if (now - c.last_status_ns >= kNsPerSecond) {
      nlohmann::json s = status ? status() : nlohmann::json::object();
      s["monitor_clients"] = clients.load();
      s["live"] = Live(now);
      out += Event("status", s);
      c.last_status_ns = now;
    }
    if (out.empty()) return true;
    if (!sink.write(out.data(), out.size())) return false;  // gone, or the write timed out
    bytes += static_cast<std::int64_t>(out.size());
    return true;
  }

  // Rate and latency over the last 5 s of published frames.
  nlohmann::json Live(TimestampNs now) {
    std::vector<double> lat;
    {
      std::lock_guard<std::mutex> lock(mutex);
      for (const auto& [t, l] : recent)
        if (now - t <= 5 * kNsPerSecond) lat.push_back(l);
    }
    std::sort(lat.begin(), lat.end());
    auto pct = [&](double q) {
      return lat.empty() ? 0.0 : lat[std::min(lat.size() - 1, static_cast<size_t>(q * lat.size()))];
    };
    return {{"rate_msg_s", lat.size() / 5.0},
            {"latency_p50_ms", pct(0.5)},
            {"latency_p99_ms", pct(0.99)}};
  }

  void Routes() {
    server.set_payload_max_length(64 * 1024);
    server.set_read_timeout(5, 0);
    server.set_write_timeout(2, 0);  // a stalled client loses its connection after 2 s
    // Each open page holds one thread for its events: 24 serve about 20 pages.
    server.new_task_queue = [] { return new httplib::ThreadPool(24); };
    // SO_REUSEADDR only: httplib's default adds SO_REUSEPORT, with which a
    // second daemon would share a port in use instead of failing to bind.
    server.set_socket_options([](socket_t sock) {
      int yes = 1;
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof(yes));
    });
    server.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      if (Authorised(req)) return httplib::Server::HandlerResponse::Unhandled;
      res.status = 401;
      res.set_header("WWW-Authenticate", "Bearer");
      res.set_content(R"({"ok": false, "error": "missing or wrong token"})", "application/json");
      return httplib::Server::HandlerResponse::Handled;
    });
    server.set_error_handler([](const httplib::Request&, httplib::Response& res) {
      if (res.body.empty())
        res.set_content(fmt::format(R"({{"ok": false, "error": "HTTP {}"}})", res.status),
                        "application/json");
    });
    server.Get("/", [](const httplib::Request&, httplib::Response& res) {
      res.set_header("Cache-Control", "no-cache");
      res.set_content(kMonitorPage, "text/html; charset=utf-8");
    });
    server.Get("/events", [this](const httplib::Request&, httplib::Response& res) {
      res.set_header("Cache-Control", "no-cache");
      auto client = std::make_shared<Client>();
      ++clients;
      res.set_chunked_content_provider(
          "text/event-stream",
          [this, client](size_t, httplib::DataSink& sink) { return Stream(*client, sink); },
          [this](bool) { --clients; });
    });
    auto image = [this](std::vector<std::string> Impl::*which, const char* type) {
      return [this, which, type](const httplib::Request& req, httplib::Response& res) {
        const size_t v = std::stoul(req.matches[1]);
        std::string body;
        {
          std::lock_guard<std::mutex> lock(mutex);
          if (v < (this->*which).size()) body = (this->*which)[v];
        }
        if (body.empty()) {
          res.status = 404;
          res.set_content(R"({"ok": false, "error": "no image of that view yet"})",
                          "application/json");
          return;
        }
        bytes += static_cast<std::int64_t>(body.size());
        res.set_header("Cache-Control", "no-store");
        res.set_content(std::move(body), type);
      };
    };
    server.Get(R"(/thumb/(\d{1,3})\.jpg)", image(&Impl::jpeg, "image/jpeg"));
    server.Get(R"(/labels/(\d{1,3})\.png)", image(&Impl::png, "image/png"));
    server.Get("/api/status", [this](const httplib::Request&, httplib::Response& res) {
      res.set_content((status ? status() : nlohmann::json::object()).dump(), "application/json");
    });
    server.Post("/api/control", [this](const httplib::Request& req, httplib::Response& res) {
      nlohmann::json reply;
      try {
        const nlohmann::json body = nlohmann::json::parse(req.body);
        if (!body.is_object() || !body.contains("command") || !body["command"].is_string())
          throw std::invalid_argument("expected {\"command\": \"...\"}");
        const std::string cmd = body["command"].get<std::string>();
        if (cmd == "shutdown")
          throw std::invalid_argument("shutdown is not offered by the monitor (stagecap ctl)");
        reply = control(body);
      } catch (const nlohmann::json::exception& e) {
        res.status = 400;
        reply = {{"ok", false}, {"error", std::string("not JSON: ") + e.what()}};
      } catch (const std::exception& e) {
        res.status = 400;
        reply = {{"ok", false}, {"error", e.what()}};
      }
      if (reply.contains("ok") && reply["ok"] == false && res.status == 200) res.status = 400;
      res.set_content(reply.dump(), "application/json");
    });
  }
};

MonitorServer::MonitorServer(const MonitorOptions& options, const pb::StreamHeader& h,
                             const std::vector<Camera>& cameras, ControlHandler control,
                             StatusProvider status)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  ThrowIfInvalid(options, "MonitorOptions");
  const auto [host, port] = SplitListen(options.listen);
  if (!IsLoopbackListen(options.listen) && options.token.empty())
    throw std::invalid_argument(
        fmt::format("monitor.listen '{}' is not a loopback address: it requires monitor.token",
                    options.listen));
  m.options = options;
  m.cameras = cameras;
  m.control = std::move(control);
  m.status = std::move(status);
  nlohmann::json joints = nlohmann::json::array();
  for (const pb::JointInfo& j : h.joints())
    joints.push_back({{"name", j.name()}, {"parent", j.parent()}});
  nlohmann::json cams = nlohmann::json::array();
  for (const Camera& c : cameras) {
    const Eigen::Vector3d centre = c.CenterWorld();
    const Eigen::Vector3d ahead = c.cam_from_world.rotation.conjugate() * Eigen::Vector3d::UnitZ();
    cams.push_back({{"name", c.name},
                    {"width", c.width},
                    {"height", c.height},
                    {"centre", {centre.x(), centre.y(), centre.z()}},
                    {"ahead", {ahead.x(), ahead.y(), ahead.z()}}});
  }
  m.header = {{"actor", h.actor()},
              {"joints", joints},
              {"canonical", h.canonical_joints()},
              {"cameras", cams},
              {"method", h.method()},
              {"fps", h.nominal_fps()},
              {"version", h.stagecap_version()},
              {"source", h.source()},
              {"thumbnail_width", options.thumbnail_width}};
  m.Routes();
  const bool bound = port == 0 ? (m.port = m.server.bind_to_any_port(host)) > 0
                               : m.server.bind_to_port(host, port);
  if (!bound)
    throw std::runtime_error(fmt::format(
        "monitor: cannot listen on {} (address in use or not this machine's)", options.listen));
  if (port != 0) m.port = port;
  m.server_thread = std::thread([&m] { m.server.listen_after_bind(); });
  // httplib's stop() does nothing before the accept loop runs (it would then
  // block for ever in accept): wait for it, so that a destructor right after
  // construction stops it.
  for (int i = 0; i < 5000 && !m.server.is_running(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  m.encoder_thread = std::thread([&m] { m.Encode(); });
  m.log->info("web monitor on http://{}:{}/{}", host, m.port,
              options.token.empty() ? "" : "?token=<monitor.token>");
}

MonitorServer::~MonitorServer() {
  Impl& m = *impl_;
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.stopping = true;
  }
  m.changed.notify_all();
  m.server.stop();
  if (m.server_thread.joinable()) m.server_thread.join();
  if (m.encoder_thread.joinable()) m.encoder_thread.join();
}

bool MonitorServer::WantThumbnails() const {
  Impl& m = *impl_;
  if (m.clients.load() == 0) return false;
  const TimestampNs now = MonotonicNowNs();
  TimestampNs last = m.last_thumbnail_ns.load();
  if (now - last < SecondsToNs(1.0 / m.options.thumbnail_fps)) return false;
  return m.last_thumbnail_ns.compare_exchange_strong(last, now);  // one caller wins
}

void MonitorServer::Publish(const pb::SkeletonFrame& f, const PipelineOutput& out) {
  Impl& m = *impl_;
  const bool thumbs = std::any_of(out.views.begin(), out.views.end(),
                                  [](const PipelineViewOutput& v) { return !v.thumbnail.empty(); });
  const TimestampNs now = MonotonicNowNs();
  {
    std::lock_guard<std::mutex> lock(m.mutex);
    m.recent.emplace_back(now, f.latency_ms());
    while (!m.recent.empty() && now - m.recent.front().first > 5 * kNsPerSecond)
      m.recent.pop_front();
  }
  const bool frame_due = now - m.last_frame_event_ns >= SecondsToNs(1.0 / m.options.frame_rate_hz);
  if (m.clients.load() == 0 || (!frame_due && !thumbs)) return;
  auto detections_of = [&](int v) {
    nlohmann::json dets = nlohmann::json::array();
    if (v >= static_cast<int>(out.views.size())) return dets;
    const ViewDetections& d = out.views[v].detections;
    for (int k = 0; k < kNumCanonicalJoints; ++k)
      dets.push_back(d.confidence[k] > 0
                         ? nlohmann::json{Round(d.uv[k].x(), 0.1), Round(d.uv[k].y(), 0.1),
                                          Round(d.confidence[k], 0.01)}
                         : nlohmann::json());
    return dets;
  };
  std::string event;
  if (frame_due) {
    nlohmann::json j;
    j["frame"] = f.frame();
    j["state"] = f.state() == pb::TRACKING_STATE_TRACKING      ? "tracking"
                 : f.state() == pb::TRACKING_STATE_INITIALISED ? "initialised"
                                                               : "searching";
    j["t"] = f.timestamp_ns() * 1e-9;
    j["latency_ms"] = Round(f.latency_ms(), 0.1);
    j["dropped"] = f.dropped_framesets();
    nlohmann::json joints = nlohmann::json::array();
    for (const pb::JointSample& s : f.joints()) joints.push_back(Vec(s.position()));
    j["joints"] = joints;
    j["neck"] = f.canonical_size() > 3 ? Vec(f.canonical(3)) : nlohmann::json();
    nlohmann::json views = nlohmann::json::array();
    for (int v = 0; v < f.views_size(); ++v) {
      const pb::ViewState& s = f.views(v);
      const nlohmann::json dets = detections_of(v);
      views.push_back({{"status", ViewStatusText(s.status())},
                       {"w_s", Round(s.w_s(), 1e-3)},
                       {"w_d", Round(s.w_d(), 1e-3)},
                       {"reliability", Round(s.reliability(), 1e-3)},
                       {"detected", s.detected_joints()},
                       {"detections", dets}});
    }
    j["views"] = views;
    event = Event("frame", j);
    m.last_frame_event_ns = now;
  }
  std::lock_guard<std::mutex> lock(m.mutex);
  if (!event.empty()) {
    m.frame_event = std::move(event);
    ++m.frame_seq;
  }
  if (thumbs) {
    m.pending_images.assign(out.views.size(), cv::Mat());
    m.pending_labels.assign(out.views.size(), cv::Mat());
    for (size_t v = 0; v < out.views.size(); ++v) {
      m.pending_images[v] = out.views[v].thumbnail;
      m.pending_labels[v] = out.views[v].thumbnail_labels;
    }
    m.pending_detections = nlohmann::json::array();
    for (int v = 0; v < static_cast<int>(out.views.size()); ++v)
      m.pending_detections.push_back(detections_of(v));
    m.pending_frame = f.frame();
    m.pending = true;
  }
  m.changed.notify_all();
}

int MonitorServer::port() const { return impl_->port; }
int MonitorServer::clients() const { return impl_->clients.load(); }
std::int64_t MonitorServer::bytes_sent() const { return impl_->bytes.load(); }
std::int64_t MonitorServer::thumbnails_encoded() const { return impl_->encoded.load(); }

}  // namespace stagecap
