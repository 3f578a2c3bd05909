#include "cli/flag_conventions.h"

#include "common/base/duration.h"
#include "common/pipeline/genre.h"

namespace lodge::cli {

StatusOr<std::chrono::milliseconds> ParseDuration(const std::string& text,
                                                  const std::string& flag) {
  return lodge::ParseDuration(text, flag);  // common/base/duration.h: one parser everywhere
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

CLI::Option* AddPrecisionFlag(CLI::App* cmd, std::string* precision) {
  return cmd->add_option("--precision", *precision, "GEMM precision of the networks")
      ->capture_default_str()
      ->check(CLI::IsMember({"fp32", "bf16"}))
      ->group(kGroupModel);
}

}  // namespace lodge::cli
