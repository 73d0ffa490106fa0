#include "acquisition/fake_gv_process.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include "acquisition/aravis_camera.h"
#include "core/time.h"

extern char** environ;

namespace stagecap {

std::optional<std::string> FakeGvCameraProcess::FindBinary() {
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "/usr/bin:/bin";
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t end = std::min(p.find(':', start), p.size());
    const std::filesystem::path candidate =
        std::filesystem::path(p.substr(start, end - start)) / kBinary;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
    start = end + 1;
  }
  return std::nullopt;
}

FakeGvCameraProcess::~FakeGvCameraProcess() { Kill(); }

void FakeGvCameraProcess::Start(double timeout_s) {
  if (running()) return;
  const auto binary = FindBinary();
  if (!binary) throw std::runtime_error(fmt::format("{} not found on PATH", kBinary));
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  std::string b = *binary, i = "-i", ip = "127.0.0.1", s = "-s", serial = "GV01";
  char* argv[] = {b.data(), i.data(), ip.data(), s.data(), serial.data(), nullptr};
  const int rc = posix_spawn(&pid_, binary->c_str(), &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    pid_ = -1;
    throw std::runtime_error(fmt::format("cannot start {}: error {}", *binary, rc));
  }
  const TimestampNs end = MonotonicNowNs() + SecondsToNs(timeout_s);
  while (MonotonicNowNs() < end) {
    int status = 0;
    if (::waitpid(pid_, &status, WNOHANG) == pid_) {
      pid_ = -1;
      throw std::runtime_error(fmt::format("{} exited at start (port 3956 in use?)", *binary));
    }
    for (const CameraInfo& c : ListAravisCameras(false))
      if (c.id == kDeviceId) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  Kill();
  throw std::runtime_error(fmt::format("{} not discovered within {} s", *binary, timeout_s));
}

void FakeGvCameraProcess::Kill() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGKILL);
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
}

}  // namespace stagecap
