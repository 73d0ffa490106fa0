#include "acquisition/frame.h"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <condition_variable>

#include "core/check.h"

namespace stagecap {

namespace {
struct FormatName {
  PixelFormat format;
  const char* name;
};
constexpr FormatName kFormatNames[] = {
    {PixelFormat::kMono8, "Mono8"},       {PixelFormat::kBayerRg8, "BayerRG8"},
    {PixelFormat::kBayerGr8, "BayerGR8"}, {PixelFormat::kBayerGb8, "BayerGB8"},
    {PixelFormat::kBayerBg8, "BayerBG8"}, {PixelFormat::kRgb8, "RGB8"},
    {PixelFormat::kBgr8, "BGR8"},         {PixelFormat::kYuyv, "YUYV"},
    {PixelFormat::kMjpeg, "MJPEG"},
};

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}
}  // namespace

const char* PixelFormatName(PixelFormat f) {
  for (const auto& n : kFormatNames)
    if (n.format == f) return n.name;
  return "?";
}

std::optional<PixelFormat> ParsePixelFormat(const std::string& name) {
  const std::string l = Lower(name);
  for (const auto& n : kFormatNames)
    if (Lower(n.name) == l) return n.format;
  if (l == "mjpg") return PixelFormat::kMjpeg;
  return std::nullopt;
}

const char* CaptureStatusName(CaptureStatus s) {
  switch (s) {
    case CaptureStatus::kOk:
      return "ok";
    case CaptureStatus::kIncomplete:
      return "incomplete";
    case CaptureStatus::kMissingPackets:
      return "missing_packets";
    case CaptureStatus::kTimeout:
      return "timeout";
  }
  return "?";
}

struct BufferPool::State {
  std::mutex mutex;
  std::condition_variable returned;
  std::vector<FrameBuffer*> free;
  std::vector<std::unique_ptr<FrameBuffer>> all;
};

BufferPool::BufferPool(int count, int width, int height)
    : state_(std::make_shared<State>()), count_(count), width_(width), height_(height) {
  STAGECAP_CHECK(count >= 1 && width > 0 && height > 0);
  for (int i = 0; i < count; ++i) {
    auto b = std::make_unique<FrameBuffer>();
    b->image.create(height, width, CV_8UC3);
    b->image.setTo(cv::Scalar::all(0));  // touch the pages now, not on the first frame
    state_->free.push_back(b.get());
    state_->all.push_back(std::move(b));
  }
}

BufferPool::~BufferPool() = default;

namespace {
FramePtr Wrap(FrameBuffer* b, std::shared_ptr<BufferPool::State> state);
}

FramePtr BufferPool::TryAcquire() {
  FrameBuffer* b = nullptr;
  {
    std::lock_guard lock(state_->mutex);
    if (state_->free.empty()) return nullptr;
    b = state_->free.back();
    state_->free.pop_back();
  }
  return Wrap(b, state_);
}

FramePtr BufferPool::Acquire(TimestampNs timeout_ns) {
  FrameBuffer* b = nullptr;
  {
    std::unique_lock lock(state_->mutex);
    if (!state_->returned.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                                   [&] { return !state_->free.empty(); }))
      return nullptr;
    b = state_->free.back();
    state_->free.pop_back();
  }
  return Wrap(b, state_);
}

namespace {
FramePtr Wrap(FrameBuffer* b, std::shared_ptr<BufferPool::State> state) {
  b->meta = FrameMetadata{};
  // The deleter keeps the storage alive until the last handle is gone.
  return FramePtr(b, [state = std::move(state)](FrameBuffer* p) {
    {
      std::lock_guard lock(state->mutex);
      state->free.push_back(p);
    }
    state->returned.notify_one();
  });
}
}  // namespace

int BufferPool::available() const {
  std::lock_guard lock(state_->mutex);
  return static_cast<int>(state_->free.size());
}

}  // namespace stagecap
