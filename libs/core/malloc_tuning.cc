#include "core/malloc_tuning.h"

#include <algorithm>
#include <cstdlib>
#include <thread>

#include <fmt/format.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace stagecap {

std::string TuneMallocForFrames(bool frame_buffers) {
#if defined(__GLIBC__)
  std::string done;
  if (std::getenv("MALLOC_ARENA_MAX") == nullptr) {
    const int arenas = std::max(4, static_cast<int>(std::thread::hardware_concurrency()));
    if (mallopt(M_ARENA_MAX, arenas) == 1) done += fmt::format("arenas <= {}", arenas);
  }
  if (!frame_buffers) return done;
  const bool tunables = std::getenv("GLIBC_TUNABLES") != nullptr;
  constexpr int kMmapThreshold = 32 << 20;   // glibc's maximum on 64-bit
  constexpr int kTrimThreshold = 128 << 20;  // free heap top kept for the next frame
  if (!tunables && std::getenv("MALLOC_MMAP_THRESHOLD_") == nullptr &&
      mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1)
    done += fmt::format("{}mmap threshold {} MiB", done.empty() ? "" : ", ", kMmapThreshold >> 20);
  if (!tunables && std::getenv("MALLOC_TRIM_THRESHOLD_") == nullptr &&
      mallopt(M_TRIM_THRESHOLD, kTrimThreshold) == 1)
    done += fmt::format("{}trim threshold {} MiB", done.empty() ? "" : ", ", kTrimThreshold >> 20);
  return done;
#else
  return {};
#endif
}

}  // namespace stagecap
