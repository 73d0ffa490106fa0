#include "acquisition/aravis_camera.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <utility>
#include <vector>

#include <arv.h>
#include <fmt/format.h>

#include "acquisition/pixel_convert.h"
#include "core/logging.h"

namespace stagecap {

namespace {

std::mutex& AravisMutex() {
  static std::mutex m;
  return m;
}

void EnableFakeLocked() {
  static bool enabled = false;
  if (!enabled) {
    arv_enable_interface("Fake");
    enabled = true;
  }
}

struct TransportFormat {
  PixelFormat format;
  ArvPixelFormat arv;
};
constexpr TransportFormat kTransportFormats[] = {
    {PixelFormat::kMono8, ARV_PIXEL_FORMAT_MONO_8},
    {PixelFormat::kBayerRg8, ARV_PIXEL_FORMAT_BAYER_RG_8},
    {PixelFormat::kBayerGr8, ARV_PIXEL_FORMAT_BAYER_GR_8},
    {PixelFormat::kBayerGb8, ARV_PIXEL_FORMAT_BAYER_GB_8},
    {PixelFormat::kBayerBg8, ARV_PIXEL_FORMAT_BAYER_BG_8},
    {PixelFormat::kRgb8, ARV_PIXEL_FORMAT_RGB_8_PACKED},
    {PixelFormat::kBgr8, ARV_PIXEL_FORMAT_BGR_8_PACKED},
    {PixelFormat::kYuyv, ARV_PIXEL_FORMAT_YUV_422_YUYV_PACKED},
};

std::optional<ArvPixelFormat> ToArv(PixelFormat f) {
  for (const auto& t : kTransportFormats)
    if (t.format == f) return t.arv;
  return std::nullopt;
}
std::optional<PixelFormat> FromArv(ArvPixelFormat a) {
  for (const auto& t : kTransportFormats)
    if (t.arv == a) return t.format;
  return std::nullopt;
}

CaptureStatus FromArvStatus(ArvBufferStatus s) {
  switch (s) {
    case ARV_BUFFER_STATUS_SUCCESS:
      return CaptureStatus::kOk;
    case ARV_BUFFER_STATUS_MISSING_PACKETS:
      return CaptureStatus::kMissingPackets;
    case ARV_BUFFER_STATUS_TIMEOUT:
      return CaptureStatus::kTimeout;
    default:
      return CaptureStatus::kIncomplete;
  }
}

std::string Str(const char* s) { return s ? s : ""; }

}  // namespace

struct AravisCamera::Impl {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  std::vector<ArvStream*> lost_streams;  // of a lost camera, released with it (DoClose)
  gulong lost_handler = 0;
  std::string device_id;
  bool gv = false;
  // The GigE camera's IP address when it was last open (kept across Close):
  // a reopen asks that address first (unicast), before a discovery.
  std::string last_address;
};

std::vector<CameraInfo> ListAravisCameras(bool include_fake) {
  std::lock_guard lock(AravisMutex());
  if (include_fake) EnableFakeLocked();
  arv_update_device_list();
  std::vector<CameraInfo> out;
  for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
    CameraInfo c;
    c.backend = "aravis";
    c.id = Str(arv_get_device_id(i));
    c.serial = Str(arv_get_device_serial_nbr(i));
    c.vendor = Str(arv_get_device_vendor(i));
    c.model = Str(arv_get_device_model(i));
    c.protocol = Str(arv_get_device_protocol(i));
    if (!include_fake && c.protocol == "Fake") continue;
    out.push_back(std::move(c));
  }
  return out;
}

AravisCamera::AravisCamera(std::string name, std::string id_or_serial)
    : CameraDevice(std::move(name)), id_or_serial_(std::move(id_or_serial)), impl_(new Impl) {}

AravisCamera::~AravisCamera() {
  try {
    Close();
  } catch (const std::exception& e) {
    GetLogger("acquisition")->warn("camera '{}': close: {}", name(), e.what());
  }
  if (releasing_.joinable()) releasing_.join();
  delete impl_;
}

namespace {
// Throws CameraError (through fail) when error is set, freeing it.
template <typename Fail>
void Throw(GError*& error, const char* what, Fail&& fail) {
  if (error == nullptr) return;
  const std::string msg = fmt::format("{}: {}", what, error->message);
  g_clear_error(&error);
  fail(msg);
}
}  // namespace

void AravisCamera::DoOpen() {
  auto fail = [this](const std::string& m) { Fail(m); };
  std::lock_guard lock(AravisMutex());
  const bool fake = id_or_serial_.rfind("Fake", 0) == 0;
  if (fake) EnableFakeLocked();
  std::string id;
  ArvCamera* cam = nullptr;
  GError* error = nullptr;
  if (!fake && !impl_->last_address.empty()) {
    // A camera that was open (reconnecting): its last address answers a
    // unicast request as soon as the camera is up, where a discovery waits
    // Aravis' fixed second for broadcast replies (docs/hardening.md, soak).
    cam = arv_camera_new(impl_->last_address.c_str(), &error);
    g_clear_error(&error);
    if (cam != nullptr) {
      // The serial it had when it was last open (another camera may have
      // taken the address meanwhile).
      const std::string serial = Str(arv_camera_get_device_serial_number(cam, nullptr));
      if (!serial.empty() && serial == info_.serial) {
        id = impl_->device_id;
      } else {
        g_object_unref(cam);
        cam = nullptr;
      }
    }
  }
  if (cam == nullptr && !fake) {
    arv_update_device_list();
    std::vector<std::string> known;
    for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
      const std::string dev = Str(arv_get_device_id(i));
      if (dev == id_or_serial_ || Str(arv_get_device_serial_nbr(i)) == id_or_serial_) id = dev;
      known.push_back(dev);
    }
    if (id.empty())
      Fail(fmt::format(
          "Aravis camera '{}' not found (connected: {})", id_or_serial_,
          known.empty() ? std::string("none") : fmt::format("{}", fmt::join(known, ", "))));
  } else if (cam == nullptr) {
    id = id_or_serial_;
  }
  if (cam == nullptr) cam = arv_camera_new(id.c_str(), &error);
  if (cam == nullptr || error != nullptr) {
    if (cam) g_object_unref(cam);
    if (error == nullptr) Fail(fmt::format("cannot open Aravis camera '{}'", id));
    Throw(error, fmt::format("cannot open Aravis camera '{}'", id).c_str(), fail);
  }
  impl_->camera = cam;
  impl_->device_id = id;
  impl_->gv = arv_camera_is_gv_device(cam);
  if (impl_->gv) {
    GSocketAddress* socket_address =
        arv_gv_device_get_device_address(ARV_GV_DEVICE(arv_camera_get_device(cam)));
    if (socket_address != nullptr && G_IS_INET_SOCKET_ADDRESS(socket_address)) {
      GInetAddress* address =
          g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(socket_address));
      gchar* text = g_inet_address_to_string(address);
      impl_->last_address = text ? text : "";
      g_free(text);
    }
  }
  info_.backend = "aravis";
  info_.id = id;
  info_.serial = Str(arv_camera_get_device_serial_number(cam, nullptr));
  info_.vendor = Str(arv_camera_get_vendor_name(cam, nullptr));
  info_.model = Str(arv_camera_get_model_name(cam, nullptr));
  info_.protocol = impl_->gv ? "GigEVision" : arv_camera_is_uv_device(cam) ? "USB3Vision" : "Fake";
  ArvDevice* device = arv_camera_get_device(cam);
  impl_->lost_handler =
      g_signal_connect(device, "control-lost", G_CALLBACK(+[](ArvDevice*, gpointer self) {
                         static_cast<AravisCamera*>(self)->ReportLoss("control channel lost");
                       }),
                       this);
  GetLogger("acquisition")
      ->info("camera '{}': opened Aravis {} '{}' (serial {}, {} {})", name(), info_.protocol, id,
             info_.serial, info_.vendor, info_.model);
}

void AravisCamera::DoConfigure(const StreamConfig& config) {
  auto fail = [this](const std::string& m) { Fail(m); };
  ArvCamera* cam = impl_->camera;
  GError* error = nullptr;
  if (impl_->gv) {
    arv_camera_gv_set_packet_size(cam, 1400, &error);
    Throw(error, "set packet size 1400", fail);
    arv_camera_gv_set_stream_options(cam, ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
  }
  // Pixel format, checked against what the camera offers.
  const auto arv_format = ToArv(config.pixel_format);
  guint n = 0;
  gint64* offered = arv_camera_dup_available_pixel_formats(cam, &n, &error);
  Throw(error, "list pixel formats", fail);
  std::vector<std::string> names;
  bool ok = false;
  for (guint i = 0; i < n; ++i) {
    const auto f = FromArv(static_cast<ArvPixelFormat>(offered[i]));
    if (f) names.push_back(PixelFormatName(*f));
    if (arv_format && offered[i] == static_cast<gint64>(*arv_format)) ok = true;
  }
  g_free(offered);
  if (!ok)
    Fail(fmt::format("pixel format {} not supported (supported here: {})",
                     PixelFormatName(config.pixel_format), fmt::join(names, ", ")));
  arv_camera_stop_acquisition(cam, nullptr);  // a previous session may have left it running
  arv_camera_set_pixel_format(cam, *arv_format, &error);
  Throw(error, "set pixel format", fail);
  arv_camera_set_region(cam, config.offset_x, config.offset_y, config.width, config.height, &error);
  Throw(error, "set region", fail);
  gint x = 0, y = 0, w = 0, h = 0;
  arv_camera_get_region(cam, &x, &y, &w, &h, &error);
  Throw(error, "get region", fail);
  if (x != config.offset_x || y != config.offset_y || w != config.width || h != config.height)
    Fail(fmt::format("region {}x{}+{}+{} not accepted (camera set {}x{}+{}+{})", config.width,
                     config.height, config.offset_x, config.offset_y, w, h, x, y));
  arv_camera_set_acquisition_mode(cam, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
  Throw(error, "set acquisition mode", fail);
  switch (config.trigger) {
    case TriggerMode::kFreeRun:
      arv_camera_clear_triggers(cam, &error);
      Throw(error, "clear triggers", fail);
      break;
    case TriggerMode::kSoftware:
      arv_camera_set_trigger(cam, "Software", &error);
      Throw(error, "set software trigger", fail);
      break;
    case TriggerMode::kHardware:
      arv_camera_set_trigger(cam, config.trigger_line.c_str(), &error);
      Throw(error, fmt::format("set hardware trigger on {}", config.trigger_line).c_str(), fail);
      break;
  }
  CameraControls controls = config.controls;
  controls.fps = config.fps;
  DoSetControls(controls);
  ptp_enabled_ = false;
  if (config.ptp) {
    for (const char* feature : {"PtpEnable", "GevIEEE1588"}) {
      if (arv_camera_is_feature_available(cam, feature, nullptr)) {
        arv_camera_set_boolean(cam, feature, TRUE, &error);
        Throw(error, fmt::format("enable {}", feature).c_str(), fail);
        ptp_enabled_ = true;
        break;
      }
    }
    if (!ptp_enabled_)
      GetLogger("acquisition")
          ->warn("camera '{}': PTP requested but not supported; using the camera clock", name());
  }
}

void AravisCamera::DoSetControls(const CameraControls& controls) {
  auto fail = [this](const std::string& m) { Fail(m); };
  ArvCamera* cam = impl_->camera;
  GError* error = nullptr;
  auto in_bounds = [&](const char* what, double v, double lo, double hi) {
    if (v < lo || v > hi) Fail(fmt::format("{} {} out of range [{}, {}]", what, v, lo, hi));
  };
  double lo = 0, hi = 0;
  if (controls.exposure_us) {
    arv_camera_get_exposure_time_bounds(cam, &lo, &hi, &error);
    Throw(error, "exposure bounds", fail);
    in_bounds("exposure_us", *controls.exposure_us, lo, hi);
    arv_camera_set_exposure_time(cam, *controls.exposure_us, &error);
    Throw(error, "set exposure", fail);
  }
  if (controls.gain_db) {
    arv_camera_get_gain_bounds(cam, &lo, &hi, &error);
    Throw(error, "gain bounds", fail);
    in_bounds("gain_db", *controls.gain_db, lo, hi);
    arv_camera_set_gain(cam, *controls.gain_db, &error);
    Throw(error, "set gain", fail);
  }
  if (controls.fps && arv_camera_is_frame_rate_available(cam, nullptr)) {
    arv_camera_get_frame_rate_bounds(cam, &lo, &hi, &error);
    Throw(error, "frame rate bounds", fail);
    in_bounds("fps", *controls.fps, lo, hi);
    arv_camera_set_frame_rate(cam, *controls.fps, &error);
    Throw(error, "set frame rate", fail);
  }
}

CameraControls AravisCamera::ReadControls() const {
  CameraControls c;
  if (impl_->camera == nullptr) Fail("ReadControls() on a camera that is not open");
  GError* error = nullptr;
  c.exposure_us = arv_camera_get_exposure_time(impl_->camera, &error);
  g_clear_error(&error);
  c.gain_db = arv_camera_get_gain(impl_->camera, &error);
  g_clear_error(&error);
  c.fps = arv_camera_get_frame_rate(impl_->camera, &error);
  g_clear_error(&error);
  return c;
}

void AravisCamera::DoStart() {
  auto fail = [this](const std::string& m) { Fail(m); };
  ArvCamera* cam = impl_->camera;
  GError* error = nullptr;
  ArvStream* stream = arv_camera_create_stream(cam, nullptr, nullptr, &error);
  if (stream == nullptr || error != nullptr) {
    if (stream) g_object_unref(stream);
    if (error == nullptr) Fail("cannot create stream");
    Throw(error, "create stream", fail);
  }
  if (impl_->gv) g_object_set(stream, "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, nullptr);
  const guint payload = arv_camera_get_payload(cam, &error);
  if (error) g_object_unref(stream);
  Throw(error, "payload size", fail);
  for (int i = 0; i < config_.num_buffers; ++i)
    arv_stream_push_buffer(stream, arv_buffer_new_allocate(payload));
  impl_->stream = stream;
  arv_camera_start_acquisition(cam, &error);
  if (error) {
    g_clear_object(&impl_->stream);
    Throw(error, "start acquisition", fail);
  }
  stop_ = false;
  thread_ = std::thread([this] { Run(); });
}

void AravisCamera::Run() {
  const auto logger = GetLogger("acquisition");
  const TimestampNs loss_ns = SecondsToNs(config_.loss_timeout_s);
  const TimestampNs start_ns = MonotonicNowNs();
  TimestampNs last_ns = start_ns;
  bool first = true;
  while (!stop_.load()) {
    ArvBuffer* buffer = arv_stream_timeout_pop_buffer(impl_->stream, 50'000);  // us
    const TimestampNs now = MonotonicNowNs();
    if (buffer == nullptr) {
      if (config_.trigger == TriggerMode::kFreeRun && now - last_ns > loss_ns)
        ReportLoss(fmt::format("no frame for {:.1f} s", NsToSeconds(now - last_ns)));
      continue;
    }
    if (first)
      logger->debug("camera '{}': first buffer {:.0f} ms after the start, status {}", name(),
                    (now - start_ns) * 1e-6, static_cast<int>(arv_buffer_get_status(buffer)));
    first = false;
    last_ns = now;
    FramePtr frame = pool().TryAcquire();
    if (!frame) {
      CountDrop();
      logger->debug("camera '{}': no free buffer, frame dropped", name());
      arv_stream_push_buffer(impl_->stream, buffer);
      continue;
    }
    frame->meta.frame_id = static_cast<std::int64_t>(arv_buffer_get_frame_id(buffer));
    frame->meta.device_timestamp_ns = static_cast<TimestampNs>(arv_buffer_get_timestamp(buffer));
    frame->meta.host_timestamp_ns = now;
    frame->meta.status = FromArvStatus(arv_buffer_get_status(buffer));
    bool converted = false;
    // Only complete buffers carry valid part descriptions; a partial one is
    // delivered black with its status.
    if (arv_buffer_get_status(buffer) == ARV_BUFFER_STATUS_SUCCESS &&
        arv_buffer_get_payload_type(buffer) == ARV_BUFFER_PAYLOAD_TYPE_IMAGE) {
      size_t size = 0;
      const void* data = arv_buffer_get_image_data(buffer, &size);
      const auto format = FromArv(arv_buffer_get_image_pixel_format(buffer));
      if (format && arv_buffer_get_image_width(buffer) == config_.width &&
          arv_buffer_get_image_height(buffer) == config_.height)
        converted = ConvertToBgr(static_cast<const std::uint8_t*>(data), size, *format,
                                 config_.width, config_.height, 0, frame->image);
    }
    if (!converted) frame->image.setTo(cv::Scalar::all(0));
    arv_stream_push_buffer(impl_->stream, buffer);
    if (!converted && frame->meta.status == CaptureStatus::kOk)
      frame->meta.status = CaptureStatus::kIncomplete;
    Deliver(std::move(frame));
  }
}

void AravisCamera::DoStop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  // A lost camera is not asked to stop, and its stream is released with the
  // camera in DoClose: GigE Vision retries each command for seconds when
  // nothing answers (a camera that rebooted has stopped anyway, one that is
  // still there is restarted by the next Start).
  if (lost()) {
    GetLogger("acquisition")->debug("camera '{}': lost, not stopping acquisition", name());
    if (impl_->stream != nullptr) impl_->lost_streams.push_back(std::exchange(impl_->stream, nullptr));
    return;
  }
  GError* error = nullptr;
  if (impl_->camera) arv_camera_stop_acquisition(impl_->camera, &error);
  if (error) {
    GetLogger("acquisition")->warn("camera '{}': stop acquisition: {}", name(), error->message);
    g_clear_error(&error);
  }
  g_clear_object(&impl_->stream);
}

void AravisCamera::DoClose() {
  if (impl_->camera == nullptr) return;
  if (impl_->lost_handler)
    g_signal_handler_disconnect(arv_camera_get_device(impl_->camera), impl_->lost_handler);
  impl_->lost_handler = 0;
  if (lost() || !impl_->lost_streams.empty()) {
    // Nothing answers a lost GigE camera: Aravis retries the stream's and
    // the device's goodbyes for seconds in their unrefs. Release them aside
    // (streams before their camera); Aravis objects of different cameras are
    // independent (the process-wide lock guards the device list, which
    // releasing does not touch).
    if (releasing_.joinable()) releasing_.join();
    releasing_ = std::thread([streams = std::exchange(impl_->lost_streams, {}),
                              camera = std::exchange(impl_->camera, nullptr)] {
      for (ArvStream* stream : streams) g_object_unref(stream);
      g_object_unref(camera);
    });
    return;
  }
  std::lock_guard lock(AravisMutex());
  g_clear_object(&impl_->camera);
}

void AravisCamera::DoSoftwareTrigger() {
  GError* error = nullptr;
  arv_camera_software_trigger(impl_->camera, &error);
  Throw(error, "software trigger", [this](const std::string& m) { Fail(m); });
}

}  // namespace stagecap
