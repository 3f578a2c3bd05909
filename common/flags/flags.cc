#include "common/flags/flags.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>

#include "common/base/duration.h"
#include "common/base/status.h"

namespace lodge::flags {
namespace {

// A bad value of a hidden option. CLI11 names a hidden option "" in its own ValidationError
// (Option::get_name() of group ""), so the old spellings throw this, which carries the name and
// is not caught by CLI11's validator loop; it reaches the caller of App::parse as a ParseError.
class HiddenOptionError : public CLI::ParseError {
 public:
  HiddenOptionError(const std::string& name, const std::string& message)
      : CLI::ParseError("HiddenOptionError", name + ": " + message,
                        CLI::ExitCodes::ValidationError) {}
};

}  // namespace

std::string FormatDuration(std::chrono::milliseconds d) {
  const int64_t ms = d.count();
  if (ms == 0) return "0";
  if (ms % 86400000 == 0) return std::to_string(ms / 86400000) + "d";
  if (ms % 3600000 == 0) return std::to_string(ms / 3600000) + "h";
  if (ms % 60000 == 0) return std::to_string(ms / 60000) + "m";
  if (ms % 1000 == 0) return std::to_string(ms / 1000) + "s";
  return std::to_string(ms) + "ms";
}

CLI::Validator DurationMs() {
  return CLI::Validator(
      [](std::string& value) {
        StatusOr<std::chrono::milliseconds> d = ParseDuration(value, "");
        if (!d.ok()) return "expected a duration such as 30s, 500ms, 2m or 1h, got '" + value + "'";
        value = std::to_string(d->count());
        return std::string();
      },
      "");  // the option's type_name says DURATION
}

CLI::Validator PositiveDurationMs(std::chrono::milliseconds max) {
  return CLI::Validator(
      [max](std::string& value) {
        StatusOr<std::chrono::milliseconds> d = ParseDuration(value, "");
        if (!d.ok()) return "expected a duration such as 30s, 500ms, 2m or 1h, got '" + value + "'";
        if (d->count() <= 0)
          return "expected a duration above zero such as 1s, got '" + value + "'";
        if (*d > max) return "at most " + FormatDuration(max) + ", got '" + value + "'";
        value = std::to_string(d->count());
        return std::string();
      },
      "");
}

std::string CommandPath(const CLI::App* cmd) {
  std::string path;
  for (const CLI::App* app = cmd; app != nullptr; app = app->get_parent()) {
    std::string name = app->get_name();
    if (app->get_parent() == nullptr) name = std::filesystem::path(name).filename().string();
    if (name.empty()) continue;
    path = path.empty() ? name : name + " " + path;
  }
  return path;
}

void WarnDeprecated(const CLI::App* cmd, const std::string& old_name, const std::string& new_name) {
  std::fprintf(stderr, "%s: warning: %s is deprecated; use %s\n", CommandPath(cmd).c_str(),
               old_name.c_str(), new_name.c_str());
}

CLI::Option* AddDaemonDuration(CLI::App* app, const std::string& name,
                               const std::string& description, int64_t* target_ms,
                               const std::string& old_name, std::chrono::milliseconds old_unit) {
  CLI::Option* opt = app->add_option(name, *target_ms, description)
                         ->transform(PositiveDurationMs())
                         ->type_name("DURATION")
                         ->default_str(FormatDuration(std::chrono::milliseconds(*target_ms)));
  AddDeprecatedUnitAlias(app, old_name, name + " DURATION", old_unit, target_ms);
  return opt;
}

CLI::Option* AddDeprecatedUnitAlias(CLI::App* cmd, const std::string& old_name,
                                    const std::string& new_name, std::chrono::milliseconds unit,
                                    int64_t* target_ms, std::chrono::milliseconds max) {
  CLI::Option* opt = cmd->add_option(old_name, *target_ms, "deprecated: use " + new_name);
  opt->group("");  // hidden
  opt->transform(CLI::Validator(
      [cmd, old_name, new_name, unit, max](std::string& value) {
        WarnDeprecated(cmd, old_name, new_name);
        char* end = nullptr;
        const double v = std::strtod(value.c_str(), &end);
        const bool number = !value.empty() && end == value.c_str() + value.size();
        const double ms = std::round(v * static_cast<double>(unit.count()));
        if (!number || !std::isfinite(v) || !(ms >= 1)) {  // also NaN; 0.1 of "-ms" rounds to 0
          throw HiddenOptionError(old_name, "expected a number above zero, got '" + value + "'");
        }
        if (ms > static_cast<double>(max.count())) {
          throw HiddenOptionError(old_name,
                                  "at most " + FormatDuration(max) + ", got '" + value + "'");
        }
        value = std::to_string(static_cast<int64_t>(ms));
        return std::string();
      },
      ""));
  return opt;
}

CLI::Option* AddRemovedOption(CLI::App* cmd, const std::string& old_name,
                              const std::string& message) {
  auto sink = std::make_shared<std::string>();
  CLI::Option* opt = cmd->add_option(old_name, *sink, "removed: " + message);
  opt->group("");
  opt->check(CLI::Validator([old_name, message, sink](std::string&)
                                -> std::string { throw HiddenOptionError(old_name, message); },
                            ""));
  return opt;
}

int ExitForParseError(CLI::App& app, const CLI::ParseError& e) {
  if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) {
    return app.exit(e);  // --help, --version: printed on stdout
  }
  const std::string name = CommandPath(&app);
  std::fprintf(stderr, "%s: %s\nRun '%s --help' for the flags.\n", name.c_str(), e.what(),
               name.c_str());
  constexpr int kExitUsage = 2;  // bad flags (cli/command.h, the daemons' mains)
  return kExitUsage;
}

}  // namespace lodge::flags
