#pragma once
// Small helpers shared by the benchmarks in tools/bench (header-only).

#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "sim/scenario.h"

namespace stagecap::bench {

// Milliseconds since t0.
inline double Ms(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// A built-in scenario with its cameras at `size` ("WxH"); throws
// std::runtime_error naming --size on a malformed size.
inline Scenario LoadScenarioAtSize(const std::string& name, const std::string& size) {
  Scenario sc = LoadScenario(name);
  int w = 0, h = 0;
  if (std::sscanf(size.c_str(), "%dx%d", &w, &h) != 2 || w <= 0 || h <= 0)
    throw std::runtime_error("--size: expected WxH, got '" + size + "'");
  sc.cameras.width = w;
  sc.cameras.height = h;
  return sc;
}

}  // namespace stagecap::bench
