// Logging setup. Libraries log through named spdlog loggers on stderr ("model", "features",
// "pipeline", "coordinator", "worker", "cli"); stdout is reserved for results. Call
// InitLogging once from main(); GetLogger() is safe from any thread.
#ifndef LODGE_COMMON_BASE_LOGGING_H_
#define LODGE_COMMON_BASE_LOGGING_H_

#include <spdlog/spdlog.h>

#include <memory>
#include <string>

namespace lodge {

enum class LogLevel { kTrace, kDebug, kInfo, kWarn, kError, kOff };

// Parses "trace|debug|info|warn|error|off"; unknown text gives kInfo.
LogLevel ParseLogLevel(const std::string& text);
// Sets the level of every lodge logger, present and future. The default is kInfo, or the
// LODGE_LOG_LEVEL environment variable if set.
void InitLogging(LogLevel level);
// The named logger, created on first use (stderr, colour when a terminal, thread id shown).
std::shared_ptr<spdlog::logger> GetLogger(const std::string& name);

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_LOGGING_H_
