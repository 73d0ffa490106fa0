// Fuzz harness: a session's session.yaml and frame index (io/session.h
// SessionReader). Input: session.yaml, then a line "--- index" and the
// camera's index CSV; the scratch session holds a one-camera calibration and
// a two-frame video, so inputs that get past the metadata open real files.
#include <opencv2/videoio.hpp>

#include "core/calibration_io.h"
#include "fuzz_support.h"
#include "io/session.h"

using namespace stagecap;

namespace {

const std::filesystem::path& SessionDir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = fuzz::ScratchDir() / "session";
    std::filesystem::create_directories(d / "cameras");
    Camera c;
    c.name = "cam_01";
    c.width = 64;
    c.height = 48;
    c.fx = c.fy = 60;
    c.cx = 32;
    c.cy = 24;
    WriteCalibrationToml({c}, d / "calibration.toml");
    cv::VideoWriter video((d / "cameras/cam_01.mkv").string(), cv::CAP_FFMPEG,
                          cv::VideoWriter::fourcc('H', 'F', 'Y', 'U'), 30, cv::Size(64, 48));
    for (int f = 0; f < 2; ++f) video.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * f, 80, 120)));
    return d;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path& dir = SessionDir();
  const auto [yaml, index] = fuzz::SplitOnce(fuzz::AsText(data, size), "\n--- index\n");
  fuzz::WriteInput("session/session.yaml", yaml);
  fuzz::WriteInput("session/cameras/cam_01.csv", index);
  try {
    SessionReader session(dir);
    for (std::int64_t f = 0; f < std::min<std::int64_t>(session.num_frames(), 2); ++f)
      (void)session.ReadFrame(0, f);
  } catch (const std::exception& e) {
    // The session's directory, or the file it names outside it (an absolute
    // index or video path), leads the message.
    if (e.what()[0] != '/') fuzz::ExpectNamed(e, dir.string());
  }
  return 0;
}
