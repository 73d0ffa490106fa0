#pragma once
// Conversion of camera transport formats into the pipeline's BGR.
//
// `data` holds one frame of `format` with rows of `stride_bytes` (0: tightly
// packed), `width` x `height` pixels; `bgr` must already be CV_8UC3 of that
// size (a pooled buffer) and is written in place, never reallocated. MJPEG
// frames are decoded (size is the compressed length). Returns false when the
// data is too short or does not decode; bgr is then unspecified.
// Thread-safe (no shared state).

#include <cstddef>
#include <cstdint>

#include <opencv2/core.hpp>

#include "acquisition/frame.h"

namespace stagecap {

// Bytes of one tightly packed frame (0 for MJPEG, which is variable).
std::size_t FrameBytes(PixelFormat format, int width, int height);

bool ConvertToBgr(const std::uint8_t* data, std::size_t size, PixelFormat format, int width,
                  int height, int stride_bytes, cv::Mat& bgr);

// The inverse for tests and fakes: BGR -> format (Bayer is mosaicked, mono
// is the luma). Not for MJPEG.
std::vector<std::uint8_t> ConvertFromBgr(const cv::Mat& bgr, PixelFormat format);

}  // namespace stagecap
