// The FineDance genre table (dld/data/FineDance_dataset.py Genres_fd; 16 classes, some with two
// names), for `--genre <name|id>`.
//
// Thread safety: pure functions over an immutable table.
#ifndef LODGE_COMMON_PIPELINE_GENRE_H_
#define LODGE_COMMON_PIPELINE_GENRE_H_

#include <string>
#include <utility>
#include <vector>

#include "common/base/status.h"

namespace lodge::pipeline {

// (name, id) pairs in the official order.
const std::vector<std::pair<std::string, int>>& GenreTable();

// A name of the table (case-sensitive, as Genres_fd) or an integer in [0, num_genres).
// InvalidArgument naming `flag` and listing the names otherwise.
StatusOr<int> ParseGenre(const std::string& text, int num_genres, const std::string& flag);

// The first official name of `id` ("Breaking", "Popping", ...), or the number as text.
std::string GenreName(int id);

}  // namespace lodge::pipeline

#endif  // LODGE_COMMON_PIPELINE_GENRE_H_
