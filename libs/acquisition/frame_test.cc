#include "acquisition/frame.h"

#include <thread>

#include <catch2/catch.hpp>
#include <opencv2/imgproc.hpp>

#include "acquisition/pixel_convert.h"

namespace stagecap {
namespace {

TEST_CASE("buffer pool recycles the same storage and never allocates per frame") {
  BufferPool pool(2, 64, 48);
  FramePtr a = pool.TryAcquire();
  FramePtr b = pool.TryAcquire();
  REQUIRE(a);
  REQUIRE(b);
  CHECK(pool.TryAcquire() == nullptr);  // exhausted: the caller drops
  const uchar* data_a = a->image.data;
  a->meta.frame_id = 42;
  FramePtr a2 = a;  // handles share, never copy
  CHECK(a2->image.data == data_a);
  a.reset();
  CHECK(pool.available() == 0);  // a2 still holds it
  a2.reset();
  CHECK(pool.available() == 1);
  FramePtr c = pool.TryAcquire();
  REQUIRE(c);
  CHECK(c->image.data == data_a);
  CHECK(c->meta.frame_id == 0);  // metadata reset
  CHECK(c->image.cols == 64);
  CHECK(c->image.type() == CV_8UC3);
}

TEST_CASE("frames outlive their pool, Acquire waits for a returned buffer") {
  FramePtr keep;
  {
    BufferPool pool(1, 8, 8);
    keep = pool.TryAcquire();
    std::thread t([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      keep.reset();
    });
    FramePtr again = pool.Acquire(2 * kNsPerSecond);
    t.join();
    CHECK(again != nullptr);
    CHECK(pool.Acquire(1'000'000) == nullptr);  // times out
    keep = again;
  }
  keep->image.setTo(cv::Scalar(1, 2, 3));  // storage still valid
  CHECK(keep->image.at<cv::Vec3b>(0, 0)[2] == 3);
}

TEST_CASE("pixel formats round-trip to BGR, Bayer patterns land on the right colours") {
  cv::Mat bgr(16, 16, CV_8UC3, cv::Scalar(20, 60, 200));  // a red patch (B, G, R)
  for (PixelFormat f :
       {PixelFormat::kBayerRg8, PixelFormat::kBayerGr8, PixelFormat::kBayerGb8,
        PixelFormat::kBayerBg8, PixelFormat::kRgb8, PixelFormat::kBgr8, PixelFormat::kYuyv}) {
    INFO(PixelFormatName(f));
    const auto raw = ConvertFromBgr(bgr, f);
    CHECK(raw.size() == FrameBytes(f, 16, 16));
    cv::Mat out(16, 16, CV_8UC3);
    REQUIRE(ConvertToBgr(raw.data(), raw.size(), f, 16, 16, 0, out));
    const cv::Vec3b p = out.at<cv::Vec3b>(8, 8);
    const int tol = f == PixelFormat::kYuyv ? 16 : 6;  // our encoder is only approximate BT.601
    CHECK(std::abs(p[0] - 20) <= tol);
    CHECK(std::abs(p[1] - 60) <= tol);
    CHECK(std::abs(p[2] - 200) <= tol);
  }
  const auto mono = ConvertFromBgr(bgr, PixelFormat::kMono8);
  cv::Mat out(16, 16, CV_8UC3);
  REQUIRE(ConvertToBgr(mono.data(), mono.size(), PixelFormat::kMono8, 16, 16, 0, out));
  const cv::Vec3b p = out.at<cv::Vec3b>(3, 3);
  CHECK(p[0] == p[2]);
  CHECK(std::abs(p[1] - (0.299 * 200 + 0.587 * 60 + 0.114 * 20)) <= 1);
  // Too short a buffer is refused.
  CHECK_FALSE(ConvertToBgr(mono.data(), mono.size() - 1, PixelFormat::kMono8, 16, 16, 0, out));
  CHECK(ParsePixelFormat("bayerrg8") == PixelFormat::kBayerRg8);
  CHECK_FALSE(ParsePixelFormat("Mono16"));
}

}  // namespace
}  // namespace stagecap
