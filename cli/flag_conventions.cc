#include "cli/flag_conventions.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "common/pipeline/genre.h"

namespace lodge::cli {
namespace {

struct Unit {
  const char* suffix;
  double ms;
};
// Longest suffix first ("ms" before "m", "s").
constexpr Unit kUnits[] = {{"ms", 1}, {"s", 1000}, {"m", 60000}, {"h", 3600000}};

}  // namespace

StatusOr<std::chrono::milliseconds> ParseDuration(const std::string& text,
                                                  const std::string& flag) {
  const auto bad = [&] {
    return InvalidArgumentError(flag + " " + text +
                                ": expected a duration such as 30s, 500ms, 2m or 1h");
  };
  if (text == "0") return std::chrono::milliseconds(0);
  for (const Unit& u : kUnits) {
    const std::string suffix(u.suffix);
    if (text.size() <= suffix.size() ||
        text.compare(text.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    const std::string number = text.substr(0, text.size() - suffix.size());
    char* end = nullptr;
    const double v = std::strtod(number.c_str(), &end);
    if (end != number.c_str() + number.size() || !std::isfinite(v) || v < 0) return bad();
    const double ms = v * u.ms;
    if (ms > 1e15) return bad();
    return std::chrono::milliseconds(static_cast<int64_t>(std::llround(ms)));
  }
  return bad();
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
