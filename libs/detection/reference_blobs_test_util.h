#pragma once
// Test helper: the reference blobs make_reference.py stores next to the
// converted models (tools/models; "SCREF1", then per blob its name, dims and
// float32 data): the input it fed the TFLite reference interpreter and the
// outputs it got.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <opencv2/core.hpp>

namespace stagecap {

inline std::map<std::string, cv::Mat> ReadReferenceBlobs(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  char magic[6];
  in.read(magic, 6);
  REQUIRE(std::string(magic, 6) == "SCREF1");
  std::uint32_t count = 0;
  in.read(reinterpret_cast<char*>(&count), 4);
  std::map<std::string, cv::Mat> blobs;
  for (std::uint32_t i = 0; i < count; ++i) {
    std::uint32_t len = 0, ndims = 0;
    in.read(reinterpret_cast<char*>(&len), 4);
    std::string name(len, '\0');
    in.read(name.data(), len);
    in.read(reinterpret_cast<char*>(&ndims), 4);
    std::vector<int> dims(ndims);
    in.read(reinterpret_cast<char*>(dims.data()), 4 * ndims);
    cv::Mat m(static_cast<int>(ndims), dims.data(), CV_32F);
    in.read(reinterpret_cast<char*>(m.data), static_cast<std::streamsize>(m.total() * 4));
    REQUIRE(in.good());
    blobs[name] = m;
  }
  return blobs;
}

}  // namespace stagecap
