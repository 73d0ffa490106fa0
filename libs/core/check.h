#pragma once
// Checks for programmer errors (violated preconditions, broken invariants).
//
// A failed check logs the expression and location to stderr and aborts: it
// marks a bug, never a runtime condition. Runtime failures (files, devices,
// network, configuration) are returned or thrown instead and handled at the
// service boundary; see README "Errors".

#include <cstdio>
#include <cstdlib>

#include <fmt/format.h>

namespace stagecap::internal {

[[noreturn]] inline void CheckFailed(const char* expr, const char* file, int line,
                                     const std::string& message) {
  std::fprintf(stderr, "stagecap: check failed at %s:%d: %s%s%s\n", file, line, expr,
               message.empty() ? "" : ": ", message.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace stagecap::internal

#define STAGECAP_CHECK(expr)                                            \
  do {                                                                  \
    if (!(expr)) [[unlikely]]                                           \
      ::stagecap::internal::CheckFailed(#expr, __FILE__, __LINE__, {}); \
  } while (false)

// STAGECAP_CHECK_MSG(expr, "fmt {}", args...)
#define STAGECAP_CHECK_MSG(expr, ...)                                                         \
  do {                                                                                        \
    if (!(expr)) [[unlikely]]                                                                 \
      ::stagecap::internal::CheckFailed(#expr, __FILE__, __LINE__, fmt::format(__VA_ARGS__)); \
  } while (false)
