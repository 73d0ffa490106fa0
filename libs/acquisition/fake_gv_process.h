#pragma once
// A child process running Aravis' fake GigE Vision camera
// (`arv-fake-gv-camera-0.8 -i 127.0.0.1`) over loopback, for tests and
// benchmarks of the real GVCP/GVSP path. One per host interface (GVCP port
// 3956), so tests using it hold a CTest resource lock.
//
// Start spawns it and waits until Aravis discovers it; Kill (SIGKILL) makes
// the camera disappear mid-stream; the destructor kills and reaps it. The
// camera also dies (SIGKILL) when the thread that started it ends, so a
// program that aborts leaves no camera behind. Not thread-safe; use from one
// long-lived thread.

#include <optional>
#include <string>

#include <sys/types.h>

namespace stagecap {

class FakeGvCameraProcess {
 public:
  static constexpr const char* kBinary = "arv-fake-gv-camera-0.8";
  static constexpr const char* kDeviceId = "Aravis-Fake-GV01";  // Aravis id for serial GV01

  // Full path of the binary on PATH, or nullopt when Aravis' tools are absent.
  static std::optional<std::string> FindBinary();

  FakeGvCameraProcess() = default;
  ~FakeGvCameraProcess();
  FakeGvCameraProcess(const FakeGvCameraProcess&) = delete;
  FakeGvCameraProcess& operator=(const FakeGvCameraProcess&) = delete;

  // Spawns the camera and waits up to timeout_s for discovery. Throws
  // std::runtime_error when the binary is absent or it never shows up.
  void Start(double timeout_s = 10);
  void Kill();  // SIGKILL and reap; no-op when not running
  bool running() const { return pid_ > 0; }

 private:
  pid_t pid_ = -1;
};

}  // namespace stagecap
