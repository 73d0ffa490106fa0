#include "acquisition/pixel_convert.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/check.h"

namespace stagecap {

namespace {
int BytesPerPixel(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
    case PixelFormat::kBayerRg8:
    case PixelFormat::kBayerGr8:
    case PixelFormat::kBayerGb8:
    case PixelFormat::kBayerBg8:
      return 1;
    case PixelFormat::kYuyv:
      return 2;
    case PixelFormat::kRgb8:
    case PixelFormat::kBgr8:
      return 3;
    case PixelFormat::kMjpeg:
      return 0;
  }
  return 0;
}

// OpenCV names a Bayer pattern by the second row's second and third pixels,
// GenICam by the first row's first two: GenICam RG = OpenCV BG, and so on.
int BayerCode(PixelFormat f) {
  switch (f) {
    case PixelFormat::kBayerRg8:
      return cv::COLOR_BayerBG2BGR;
    case PixelFormat::kBayerBg8:
      return cv::COLOR_BayerRG2BGR;
    case PixelFormat::kBayerGr8:
      return cv::COLOR_BayerGB2BGR;
    case PixelFormat::kBayerGb8:
      return cv::COLOR_BayerGR2BGR;
    default:
      return -1;
  }
}

// Offsets of R and B in the 2x2 tile (row*2 + col) of each GenICam pattern.
void BayerSites(PixelFormat f, int* r, int* b) {
  switch (f) {
    case PixelFormat::kBayerRg8:
      *r = 0, *b = 3;
      break;
    case PixelFormat::kBayerBg8:
      *r = 3, *b = 0;
      break;
    case PixelFormat::kBayerGr8:
      *r = 1, *b = 2;
      break;
    default:  // GB
      *r = 2, *b = 1;
      break;
  }
}
}  // namespace

std::size_t FrameBytes(PixelFormat format, int width, int height) {
  return static_cast<std::size_t>(BytesPerPixel(format)) * width * height;
}

bool ConvertToBgr(const std::uint8_t* data, std::size_t size, PixelFormat format, int width,
                  int height, int stride_bytes, cv::Mat& bgr) {
  STAGECAP_CHECK(bgr.type() == CV_8UC3 && bgr.cols == width && bgr.rows == height);
  if (data == nullptr) return false;
  if (format == PixelFormat::kMjpeg) {
    const cv::Mat encoded(1, static_cast<int>(size), CV_8U, const_cast<std::uint8_t*>(data));
    cv::Mat decoded = cv::imdecode(encoded, cv::IMREAD_COLOR);
    if (decoded.empty() || decoded.cols != width || decoded.rows != height) return false;
    decoded.copyTo(bgr);
    return true;
  }
  const int bpp = BytesPerPixel(format);
  const std::size_t stride =
      stride_bytes > 0 ? stride_bytes : static_cast<std::size_t>(bpp) * width;
  if (size < stride * (height - 1) + static_cast<std::size_t>(bpp) * width) return false;
  void* p = const_cast<std::uint8_t*>(data);
  switch (format) {
    case PixelFormat::kMono8:
      cv::cvtColor(cv::Mat(height, width, CV_8U, p, stride), bgr, cv::COLOR_GRAY2BGR);
      return true;
    case PixelFormat::kRgb8:
      cv::cvtColor(cv::Mat(height, width, CV_8UC3, p, stride), bgr, cv::COLOR_RGB2BGR);
      return true;
    case PixelFormat::kBgr8:
      cv::Mat(height, width, CV_8UC3, p, stride).copyTo(bgr);
      return true;
    case PixelFormat::kYuyv:
      cv::cvtColor(cv::Mat(height, width, CV_8UC2, p, stride), bgr, cv::COLOR_YUV2BGR_YUYV);
      return true;
    default:
      cv::cvtColor(cv::Mat(height, width, CV_8U, p, stride), bgr, BayerCode(format));
      return true;
  }
}

std::vector<std::uint8_t> ConvertFromBgr(const cv::Mat& bgr, PixelFormat format) {
  STAGECAP_CHECK(bgr.type() == CV_8UC3 && format != PixelFormat::kMjpeg);
  const int w = bgr.cols, h = bgr.rows;
  std::vector<std::uint8_t> out(FrameBytes(format, w, h));
  cv::Mat o;
  switch (format) {
    case PixelFormat::kMono8:
      o = cv::Mat(h, w, CV_8U, out.data());
      cv::cvtColor(bgr, o, cv::COLOR_BGR2GRAY);
      break;
    case PixelFormat::kRgb8:
      o = cv::Mat(h, w, CV_8UC3, out.data());
      cv::cvtColor(bgr, o, cv::COLOR_BGR2RGB);
      break;
    case PixelFormat::kBgr8:
      o = cv::Mat(h, w, CV_8UC3, out.data());
      bgr.copyTo(o);
      break;
    case PixelFormat::kYuyv:
      for (int y = 0; y < h; ++y) {
        const auto* row = bgr.ptr<cv::Vec3b>(y);
        std::uint8_t* dst = out.data() + static_cast<std::size_t>(y) * w * 2;
        for (int x = 0; x + 1 < w; x += 2) {
          auto luma = [](const cv::Vec3b& p) { return 0.299 * p[2] + 0.587 * p[1] + 0.114 * p[0]; };
          const double y0 = luma(row[x]), y1 = luma(row[x + 1]);
          const double b = (row[x][0] + row[x + 1][0]) / 2.0, r = (row[x][2] + row[x + 1][2]) / 2.0;
          const double ym = (y0 + y1) / 2;
          dst[2 * x] = cv::saturate_cast<std::uint8_t>(y0);
          dst[2 * x + 1] = cv::saturate_cast<std::uint8_t>((b - ym) * 0.564 + 128);
          dst[2 * x + 2] = cv::saturate_cast<std::uint8_t>(y1);
          dst[2 * x + 3] = cv::saturate_cast<std::uint8_t>((r - ym) * 0.713 + 128);
        }
      }
      break;
    default: {
      int r_site = 0, b_site = 0;
      BayerSites(format, &r_site, &b_site);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const int site = (y % 2) * 2 + (x % 2);
          const cv::Vec3b& p = bgr.at<cv::Vec3b>(y, x);
          out[static_cast<std::size_t>(y) * w + x] = site == r_site   ? p[2]
                                                     : site == b_site ? p[0]
                                                                      : p[1];
        }
    }
  }
  return out;
}

}  // namespace stagecap
