#pragma once
// glibc's allocator tuned for a process that allocates and frees the same
// large buffers every frame (images, label maps, the prior's maps, graph
// buffers): call once at the start of main, before any thread starts.
//
// - Always: at most max(4, hardware threads) malloc arenas. glibc gives
//   threads arenas of their own, up to 8 per core, and keeps their pages
//   after the threads end (every recording's writer threads left the daemon
//   larger).
// - frame_buffers: also a fixed mmap threshold of 32 MiB (glibc's largest)
//   and a trim threshold of 128 MiB. By default glibc serves blocks above
//   128 KiB with mmap and raises the threshold only as such blocks are
//   freed, so a fresh process faults its buffers' pages in anew for its
//   first frames (the demo's frame 0 took 103 ms against 69, frames 2-9
//   25-40 ms against 20-23). Used by bench_tracking and bench_segmentation
//   (steady-state figures without page-fault noise); stagecapd and the CLI
//   keep glibc's default, since a 30-minute soak with it grew +1.9 %
//   against +0.3 % without (docs/hardening.md).
//
// An explicit MALLOC_ARENA_MAX, MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_
// or GLIBC_TUNABLES in the environment wins. No-op without glibc.
// Returns a line saying what was set (for a debug log), empty if nothing.

#include <string>

namespace stagecap {

std::string TuneMallocForFrames(bool frame_buffers);

}  // namespace stagecap
