// tests/util ScratchDir(): one directory per test, kept across calls within the test.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/util/test_util.h"

namespace lodge::testing {
namespace {

TEST(ScratchDir, IsTheTestsOwnAndKeepsItsFilesAcrossCalls) {
  const std::string dir = ScratchDir();
  EXPECT_NE(dir.find("ScratchDir.IsTheTestsOwnAndKeepsItsFilesAcrossCalls"), std::string::npos);
  EXPECT_TRUE(std::filesystem::is_empty(dir));
  std::ofstream(dir + "/a.txt") << "x";
  EXPECT_EQ(ScratchDir(), dir);
  EXPECT_TRUE(std::filesystem::exists(dir + "/a.txt"));
}

}  // namespace
}  // namespace lodge::testing
