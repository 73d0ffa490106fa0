#pragma once
// Frames and the recycled buffer pool of the acquisition layer.
//
// A camera delivers every frame as a FramePtr: a shared handle to a
// FrameBuffer owned by the camera's BufferPool. Frames flow through the
// synchronizer, writers and the pipeline as handles and are never copied;
// when the last handle drops, the buffer goes back to its pool (the pool's
// storage outlives the pool object while handles exist).
//
// Pixel data: FrameBuffer::image is CV_8UC3 BGR of the configured size (the
// backends convert Bayer/mono/RGB/YUYV/MJPEG into it once, on the camera's
// acquisition thread). Timestamps are ns: device_timestamp_ns on the camera's
// own clock (0 when the camera has none), host_timestamp_ns on
// CLOCK_MONOTONIC when the frame reached the host.
//
// Threading: BufferPool::TryAcquire and handle release may run on any thread
// concurrently; a FrameBuffer is written only by the thread that acquired it,
// before it is published.

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "core/time.h"

namespace stagecap {

// Pixel formats a camera can be configured for (the transport format; the
// pipeline always sees BGR). Bayer names follow GenICam (first row, first two
// pixels): kBayerRg8 starts R G / G B.
enum class PixelFormat {
  kMono8,
  kBayerRg8,
  kBayerGr8,
  kBayerGb8,
  kBayerBg8,
  kRgb8,
  kBgr8,
  kYuyv,
  kMjpeg
};
const char* PixelFormatName(PixelFormat f);  // GenICam-style: "Mono8", "BayerRG8", "YUYV", ...
// Accepts the names above (case-insensitive); nullopt otherwise.
std::optional<PixelFormat> ParsePixelFormat(const std::string& name);

// Capture status of one frame as the transport reported it.
enum class CaptureStatus { kOk, kIncomplete, kMissingPackets, kTimeout };
const char* CaptureStatusName(CaptureStatus s);

struct FrameMetadata {
  int camera = -1;            // index of the camera in its group (set by the group)
  std::int64_t frame_id = 0;  // the camera's frame counter (increasing; may restart on reconnect)
  TimestampNs device_timestamp_ns = 0;  // camera clock (PTP when enabled); 0 when unknown
  TimestampNs host_timestamp_ns = 0;    // CLOCK_MONOTONIC at arrival on the host
  CaptureStatus status = CaptureStatus::kOk;
};

struct FrameBuffer {
  cv::Mat image;  // CV_8UC3 BGR, pooled storage
  FrameMetadata meta;
};

using FramePtr = std::shared_ptr<FrameBuffer>;

// A fixed set of equally sized image buffers, allocated once and recycled.
class BufferPool {
 public:
  // count >= 1 buffers of width x height, CV_8UC3.
  BufferPool(int count, int width, int height);
  ~BufferPool();
  BufferPool(const BufferPool&) = delete;
  BufferPool& operator=(const BufferPool&) = delete;

  // A free buffer (metadata reset), or null when all are in use (the caller
  // counts a drop; acquisition never waits for the consumer).
  FramePtr TryAcquire();
  // Waits up to timeout_ns for a free buffer (for replay, which is paced by
  // its consumer); null on timeout.
  FramePtr Acquire(TimestampNs timeout_ns);

  int size() const { return count_; }
  int available() const;
  int width() const { return width_; }
  int height() const { return height_; }

  struct State;  // shared with the handles' deleters

 private:
  std::shared_ptr<State> state_;
  int count_, width_, height_;
};

}  // namespace stagecap
