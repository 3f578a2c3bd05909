#include "common/base/file_util.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "tests/util/test_util.h"

namespace lodge {
namespace {

TEST(FileUtil, AtomicWriteReplacesAndLeavesNoTemporaries) {
  const std::string dir = testing::ScratchDir();
  const std::string path = dir + "/out.txt";
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view("first")).ok());
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view("second")).ok());
  EXPECT_EQ(*ReadFileString(path), "second");
  int files = 0;
  for ([[maybe_unused]] auto& e : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);
  // Readable by others like any written file (mkostemp alone would leave 0600).
  const auto perms = std::filesystem::status(path).permissions();
  EXPECT_EQ(perms & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write |
                std::filesystem::perms::group_read | std::filesystem::perms::others_read);
}

TEST(FileUtil, UnwritableDirectoryNamesThePath) {
  Status s = WriteFileAtomically("/nonexistent_dir/x.bin", std::string_view("x"));
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("/nonexistent_dir/x.bin"), std::string::npos);
}

}  // namespace
}  // namespace lodge
