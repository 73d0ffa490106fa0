#include "core/logging.h"

#include <mutex>
#include <stdexcept>
#include <unordered_map>

#include <spdlog/sinks/stdout_color_sinks.h>

namespace stagecap {
namespace {

struct LoggerRegistry {
  std::mutex mutex;
  std::unordered_map<std::string, std::shared_ptr<spdlog::logger>> loggers;
  spdlog::sink_ptr sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
  spdlog::level::level_enum level = spdlog::level::info;
};

LoggerRegistry& Registry() {
  static LoggerRegistry* registry = new LoggerRegistry();  // never destroyed: usable at exit
  return *registry;
}

}  // namespace

std::shared_ptr<spdlog::logger> GetLogger(std::string_view subsystem) {
  LoggerRegistry& registry = Registry();
  std::lock_guard lock(registry.mutex);
  auto it = registry.loggers.find(std::string(subsystem));
  if (it != registry.loggers.end()) return it->second;
  auto logger = std::make_shared<spdlog::logger>(std::string(subsystem), registry.sink);
  logger->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
  logger->set_level(registry.level);
  registry.loggers.emplace(std::string(subsystem), logger);
  return logger;
}

void SetLogLevel(spdlog::level::level_enum level) {
  LoggerRegistry& registry = Registry();
  std::lock_guard lock(registry.mutex);
  registry.level = level;
  for (auto& [name, logger] : registry.loggers) logger->set_level(level);
}

spdlog::level::level_enum ParseLogLevel(std::string_view name) {
  const auto level = spdlog::level::from_str(std::string(name));
  // from_str maps unknown names to "off"; only accept "off" when asked for.
  if (level == spdlog::level::off && name != "off") {
    throw std::invalid_argument(fmt::format(
        "unknown log level '{}' (use trace, debug, info, warn, error, critical or off)", name));
  }
  return level;
}

}  // namespace stagecap
