#include "core/options.h"

#include "core/logging.h"

namespace stagecap::internal {
namespace {
thread_local std::string last_failure;
}

void ReportOptionFailure(std::string message) {
  GetLogger("options")->error("{}", message);
  last_failure = std::move(message);
}

std::string LastOptionFailure() { return last_failure; }

}  // namespace stagecap::internal
