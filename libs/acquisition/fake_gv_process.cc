#include "acquisition/fake_gv_process.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include <fcntl.h>
#include <fmt/format.h>
#include <signal.h>
#include <sys/prctl.h>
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
  std::string b = *binary, i = "-i", ip = "127.0.0.1", s = "-s", serial = "GV01";
  char* argv[] = {b.data(), i.data(), ip.data(), s.data(), serial.data(), nullptr};
  // fork + exec rather than posix_spawn, for PR_SET_PDEATHSIG: the camera
  // dies with the process that started it, even one that aborts (a test
  // stopped by a sanitizer report), instead of answering on port 3956 for
  // the next test. The child only makes async-signal-safe calls.
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(fmt::format("cannot start {}: fork failed", *binary));
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);  // the parent is already gone
    const int null_fd = ::open("/dev/null", O_WRONLY);
    if (null_fd >= 0) {
      ::dup2(null_fd, 1);
      ::dup2(null_fd, 2);
    }
    ::execve(b.c_str(), argv, environ);
    ::_exit(127);
  }
  pid_ = pid;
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
