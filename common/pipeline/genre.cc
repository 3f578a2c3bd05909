#include "common/pipeline/genre.h"

#include <cctype>

namespace lodge::pipeline {

const std::vector<std::pair<std::string, int>>& GenreTable() {
  static const auto* table = new std::vector<std::pair<std::string, int>>{
      {"Breaking", 0}, {"Popping", 1},   {"Locking", 2}, {"Hiphop", 3},        {"Urban", 4},
      {"Jazz", 5},     {"jazz", 5},      {"Tai", 6},     {"Uighur", 7},        {"Hmong", 8},
      {"Dai", 6},      {"Wei", 7},       {"Miao", 8},    {"HanTang", 9},       {"ShenYun", 10},
      {"Kun", 11},     {"DunHuang", 12}, {"Korean", 13}, {"Choreography", 14}, {"Chinese", 15}};
  return *table;
}

StatusOr<int> ParseGenre(const std::string& text, int num_genres, const std::string& flag) {
  for (const auto& [name, id] : GenreTable())
    if (name == text) {
      if (id >= num_genres) break;
      return id;
    }
  bool digits = !text.empty() && text.size() < 6;
  for (char c : text) digits = digits && std::isdigit(static_cast<unsigned char>(c));
  if (digits) {
    const int id = std::stoi(text);
    if (id < num_genres) return id;
  }
  std::string names;
  for (const auto& [name, id] : GenreTable()) names += (names.empty() ? "" : ", ") + name;
  return InvalidArgumentError(flag + ": unknown genre '" + text + "' (expected a name: " + names +
                              "; or an id in [0, " + std::to_string(num_genres) + "))");
}

std::string GenreName(int id) {
  for (const auto& [name, gid] : GenreTable())
    if (gid == id) return name;
  return std::to_string(id);
}

}  // namespace lodge::pipeline
