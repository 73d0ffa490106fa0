#pragma once
// Logging: one spdlog logger per subsystem ("core", "io", "acquisition", ...).
//
// All loggers share one stderr sink and one level. Per-frame messages belong at
// debug level or below; info and above are for events a studio engineer reads.
// Thread-safe: loggers may be fetched and used from any thread.

#include <memory>
#include <string>
#include <string_view>

#include <spdlog/spdlog.h>

namespace stagecap {

// Returns the logger of `subsystem`, creating it on first use. The pointer stays
// valid for the life of the process.
std::shared_ptr<spdlog::logger> GetLogger(std::string_view subsystem);

// Sets the level of every existing and future stagecap logger.
void SetLogLevel(spdlog::level::level_enum level);

// Parses "trace|debug|info|warn|error|critical|off"; throws
// std::invalid_argument naming the value otherwise.
spdlog::level::level_enum ParseLogLevel(std::string_view name);

}  // namespace stagecap
