#include "cli/flag_conventions.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "common/base/duration.h"
#include "common/pipeline/genre.h"

namespace lodge::cli {

StatusOr<std::chrono::milliseconds> ParseDuration(const std::string& text,
                                                  const std::string& flag) {
  return lodge::ParseDuration(text, flag);  // common/base/duration.h: one parser everywhere
}

std::string FormatDuration(std::chrono::milliseconds d) {
  const int64_t ms = d.count();
  if (ms == 0) return "0";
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

CLI::Validator GenreValidator() {
  std::string names;
  for (const auto& [name, id] : pipeline::GenreTable()) names += (names.empty() ? "" : ",") + name;
  return CLI::Validator(
      [](std::string& value) {
        StatusOr<int> g = pipeline::ParseGenre(value, kFineDanceGenres, "");
        return g.ok() ? std::string()
                      : "unknown genre '" + value + "' (expected a name listed in --help or 0-" +
                            std::to_string(kFineDanceGenres - 1) + ")";
      },
      "{" + names + "} or 0-" + std::to_string(kFineDanceGenres - 1));
}

void WarnDeprecated(const CLI::App* cmd, const std::string& old_name, const std::string& new_name) {
  std::fprintf(stderr, "lodge %s: warning: %s is deprecated; use %s\n", cmd->get_name().c_str(),
               old_name.c_str(), new_name.c_str());
}

CLI::Option* AddRemovedOption(CLI::App* cmd, const std::string& old_name,
                              const std::string& message) {
  auto sink = std::make_shared<std::string>();
  CLI::Option* opt = cmd->add_option(old_name, *sink, "removed: " + message);
  opt->group("");
  opt->check(CLI::Validator([message, sink](std::string&) { return message; }, ""));
  return opt;
}

CLI::Option* AddPrecisionFlag(CLI::App* cmd, std::string* precision) {
  return cmd->add_option("--precision", *precision, "GEMM precision of the networks")
      ->capture_default_str()
      ->check(CLI::IsMember({"fp32", "bf16"}))
      ->group(kGroupModel);
}

}  // namespace lodge::cli
