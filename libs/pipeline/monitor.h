#pragma once
// MonitorServer: stagecapd's live web monitor over HTTP (cpp-httplib): one
// page (HTML/JS/CSS compiled into the binary, nothing fetched from
// elsewhere) showing per camera a thumbnail with the material labels and
// the 2D detections overlaid, camera state and fps, per view sparklines of
// w_s and w_d, the 3D skeleton and the cameras, the pipeline's rate,
// latency and drops, and buttons for recording and reset.
//
// Endpoints (docs/service.md, "Web monitor"):
//   GET  /                      the page
//   GET  /events                Server-Sent Events: "header" (cameras, skeleton)
//                               on connect, "frame" per published frame (at
//                               most frame_rate_hz), "status" every second,
//                               "thumbs" when new thumbnails are encoded
//   GET  /thumb/<view>.jpg      the newest thumbnail of a view (JPEG)
//   GET  /labels/<view>.png     its material labels (PNG with alpha)
//   GET  /api/status            the service status (JSON)
//   POST /api/control           {"command": ...}: the control commands
//                               (control.h) but shutdown
// Anything else is 404; a malformed request 400; a body over 64 kB 413.
//
// A consumer of the pipeline like the ZeroMQ publisher, it never slows
// tracking: Publish() only swaps the newest frame in under a mutex; JPEG and
// PNG encoding run on the monitor's own thread, at most thumbnail_fps and
// only while a client is watching (an /events connection is open); each
// client's events are written by the server's threads with a write
// timeout, so a stalled browser loses its connection, not frames.
//
// Security: binding to anything but loopback requires `token`; with a
// token every request must carry it ("Authorization: Bearer T" or
// "?token=T"), else 401. State changes are POSTs only.

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "pipeline/pipeline.h"
#include "stagecap.pb.h"

namespace stagecap {

struct MonitorOptions {
  std::string listen = "127.0.0.1:8080";  // HOST:PORT; port 0 = any free port
  std::string token;                      // required unless `listen` is loopback
  double thumbnail_fps = 5;               // > 0: thumbnails encoded per second at most
  int thumbnail_width = 320;              // >= 16 px: thumbnails are downscaled to this width
  int jpeg_quality = 70;                  // [10, 100]
  double frame_rate_hz = 15;              // > 0: "frame" events per second at most
  // Where the page's Record button records (a new take_<date>_<time>
  // folder in it); relative paths are relative to the service config.
  std::string recordings_dir = "recordings";
  bool Check() const;
};

// True for HOST:PORT texts whose host only this machine reaches.
bool IsLoopbackListen(const std::string& listen);

class MonitorServer {
 public:
  // Handles the page's control requests (a control.h command as JSON);
  // returns the reply. Runs on a server thread.
  using ControlHandler = std::function<nlohmann::json(const nlohmann::json&)>;
  using StatusProvider = std::function<nlohmann::json()>;

  // Binds and starts serving; throws std::runtime_error naming `listen`
  // when it cannot (port in use, bad address), std::invalid_argument for
  // options that fail Check() or a non-loopback address without a token.
  MonitorServer(const MonitorOptions& options, const stream::v1::StreamHeader& header,
                const std::vector<Camera>& cameras, ControlHandler control,
                StatusProvider status);
  ~MonitorServer();
  MonitorServer(const MonitorServer&) = delete;
  MonitorServer& operator=(const MonitorServer&) = delete;

  // True when a thumbnail should be taken of the next frameset (a client is
  // watching and the last one is older than 1 / thumbnail_fps). Thread-safe.
  bool WantThumbnails() const;
  // The newest published frame; `out` may carry thumbnails (its views'
  // thumbnail / thumbnail_labels). Cheap, never blocks on clients.
  void Publish(const stream::v1::SkeletonFrame& frame, const PipelineOutput& out);

  int port() const;
  int clients() const;                 // open /events connections
  std::int64_t bytes_sent() const;     // to all clients, events and images
  std::int64_t thumbnails_encoded() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stagecap
