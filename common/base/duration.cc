#include "common/base/duration.h"

#include <cmath>
#include <cstdint>
#include <cstdlib>

namespace lodge {
namespace {

struct Unit {
  const char* suffix;
  double ms;
};
// Longest suffix first ("ms" before "m", "s").
constexpr Unit kUnits[] = {{"ms", 1}, {"s", 1000}, {"m", 60000}, {"h", 3600000}, {"d", 86400000}};
constexpr double kMaxMs = 1e15;  // ~31 700 years: anything above is a typo

}  // namespace

StatusOr<std::chrono::milliseconds> ParseDuration(const std::string& text,
                                                  const std::string& flag) {
  const auto bad = [&] {
    return InvalidArgumentError(flag + " " + text +
                                ": expected a duration such as 30s, 500ms, 2m, 1h or 7d");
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
    if (ms > kMaxMs) return bad();
    return std::chrono::milliseconds(static_cast<int64_t>(std::llround(ms)));
  }
  return bad();
}

}  // namespace lodge
