#include "common/base/duration.h"

#include <gtest/gtest.h>

namespace lodge {
namespace {

using std::chrono::milliseconds;

TEST(Duration, EveryUnitIncludingDays) {
  EXPECT_EQ(*ParseDuration("500ms", "--f"), milliseconds(500));
  EXPECT_EQ(*ParseDuration("1.5s", "--f"), milliseconds(1500));
  EXPECT_EQ(*ParseDuration("2m", "--f"), milliseconds(120000));
  EXPECT_EQ(*ParseDuration("1h", "--f"), milliseconds(3600000));
  EXPECT_EQ(*ParseDuration("7d", "--f"), milliseconds(7LL * 86400000));
  EXPECT_EQ(*ParseDuration("0", "--f"), milliseconds(0));
}

TEST(Duration, BadSpellingsNameTheFlag) {
  for (const char* bad : {"7", "7 days", "-1s", "1e300d", "s", "nans", "1.5", ""}) {
    auto d = ParseDuration(bad, "--keep-finished");
    ASSERT_FALSE(d.ok()) << bad;
    EXPECT_EQ(d.status().code(), StatusCode::kInvalidArgument);
    EXPECT_EQ(d.status().message(), std::string("--keep-finished ") + bad +
                                        ": expected a duration such as 30s, 500ms, 2m, 1h or 7d");
  }
}

}  // namespace
}  // namespace lodge
