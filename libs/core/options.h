#pragma once
// The *Options pattern (as in COLMAP).
//
// Every configurable component takes a plain struct `FooOptions` whose members
// have documented defaults (units in the name: `radius_m`, `sigma_px`), and a
//
//   bool Check() const;
//
// that validates every member with the STAGECAP_CHECK_OPTION_* macros below. A
// failed check logs the failed condition with the offending values to the
// "options" logger and makes Check() return false; it does not abort, because
// options come from users (config files, flags). Components call
// `ThrowIfInvalid(options, "FooOptions")` when they are constructed, so an
// invalid configuration surfaces as one std::invalid_argument naming the
// option, caught at the tool or service boundary.
//
//   struct RingOptions {
//     int num_cameras = 4;       // >= 1
//     double radius_m = 3.5;     // > 0
//     bool Check() const {
//       STAGECAP_CHECK_OPTION_GE(num_cameras, 1);
//       STAGECAP_CHECK_OPTION_GT(radius_m, 0.0);
//       return true;
//     }
//   };

#include <stdexcept>
#include <string>
#include <string_view>

#include <fmt/format.h>

namespace stagecap {

namespace internal {
// Logs the failure and remembers it (per thread) for ThrowIfInvalid.
void ReportOptionFailure(std::string message);
std::string LastOptionFailure();
}  // namespace internal

// Thrown by ThrowIfInvalid; what() names the options struct and the failed check.
class OptionsError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

template <typename Options>
void ThrowIfInvalid(const Options& options, std::string_view what) {
  if (!options.Check()) {
    throw OptionsError(fmt::format("invalid {}: {}", what, internal::LastOptionFailure()));
  }
}

}  // namespace stagecap

#define STAGECAP_CHECK_OPTION_IMPL(cond, text)         \
  do {                                                 \
    if (!(cond)) {                                     \
      ::stagecap::internal::ReportOptionFailure(text); \
      return false;                                    \
    }                                                  \
  } while (false)

#define STAGECAP_CHECK_OPTION(expr) STAGECAP_CHECK_OPTION_IMPL(expr, "check failed: " #expr)

#define STAGECAP_CHECK_OPTION_OP(a, op, b) \
  STAGECAP_CHECK_OPTION_IMPL((a)op(b),     \
                             fmt::format("{} " #op " {} failed ({} vs {})", #a, #b, (a), (b)))

#define STAGECAP_CHECK_OPTION_EQ(a, b) STAGECAP_CHECK_OPTION_OP(a, ==, b)
#define STAGECAP_CHECK_OPTION_NE(a, b) STAGECAP_CHECK_OPTION_OP(a, !=, b)
#define STAGECAP_CHECK_OPTION_LT(a, b) STAGECAP_CHECK_OPTION_OP(a, <, b)
#define STAGECAP_CHECK_OPTION_LE(a, b) STAGECAP_CHECK_OPTION_OP(a, <=, b)
#define STAGECAP_CHECK_OPTION_GT(a, b) STAGECAP_CHECK_OPTION_OP(a, >, b)
#define STAGECAP_CHECK_OPTION_GE(a, b) STAGECAP_CHECK_OPTION_OP(a, >=, b)
