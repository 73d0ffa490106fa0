#pragma once
// glibc's allocator tuned for a process that allocates and frees the same
// large buffers every frame (images, label maps, the prior's maps, graph
// buffers): call once at the start of main, before any thread starts.
//
// - At most max(4, hardware threads) malloc arenas: glibc gives threads
//   arenas of their own, up to 8 per core, and keeps their pages after the
//   threads end (every recording's writer threads left the daemon larger).
// - A fixed mmap threshold of 32 MiB (glibc's largest) and a trim threshold
//   of 128 MiB: by default glibc serves blocks above 128 KiB with mmap and
//   raises the threshold only as such blocks are freed, so the first frames
//   after a start fault their buffers' pages in anew each time (frame 0 of
//   the demo took 103 ms against 69, frames 2-9 25-40 ms against 20-23).
//
// An explicit MALLOC_ARENA_MAX, MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_
// or GLIBC_TUNABLES in the environment wins. No-op without glibc.
// Returns a line saying what was set (for an info log), empty if nothing.

#include <string>

namespace stagecap {

std::string TuneMallocForFrames();

}  // namespace stagecap
