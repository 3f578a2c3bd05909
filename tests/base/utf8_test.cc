// IsValidUtf8 / ToValidUtf8 against the Unicode standard's own cases (§3.9, Tables 3-7 and 3-8).
#include "common/base/utf8.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

namespace lodge {
namespace {

const std::string kFffd = "\xEF\xBF\xBD";

TEST(Utf8, WellFormedTextIsValidAndUnchanged) {
  const std::vector<std::string> valid = {"",
                                          "plain ascii",
                                          "caf\xC3\xA9",
                                          "\xE2\x82\xAC 5",
                                          "\xF0\x9F\x92\x83",
                                          "\xEF\xBF\xBF",
                                          "\xF4\x8F\xBF\xBF",
                                          std::string("nul\0in", 6)};
  for (const std::string& s : valid) {
    EXPECT_TRUE(IsValidUtf8(s)) << s;
    EXPECT_EQ(ToValidUtf8(s), s);
  }
}

TEST(Utf8, IllFormedSequencesAreRejected) {
  for (const char* s : {"\x80", "\xBF", "\xC0\x80", "\xC1\xBF",  // continuation, overlong 2-byte
                        "\xE0\x80\x80", "\xE0\x9F\xBF",          // overlong 3-byte
                        "\xED\xA0\x80", "\xED\xBF\xBF",          // surrogates
                        "\xF0\x8F\xBF\xBF",                      // overlong 4-byte
                        "\xF4\x90\x80\x80", "\xF5\x80\x80\x80",  // above U+10FFFF
                        "\xFF", "\xE2\x82", "\xF0\x9F\x92", "fortran\xA1order"}) {
    EXPECT_FALSE(IsValidUtf8(s)) << s;
    EXPECT_TRUE(IsValidUtf8(ToValidUtf8(s))) << s;
  }
}

TEST(Utf8, EachMaximalSubpartBecomesOneReplacement) {
  // Unicode §3.9, Table 3-8: 61 F1 80 80 E1 80 C2 62 80 63 80 BF 64.
  EXPECT_EQ(ToValidUtf8("\x61\xF1\x80\x80\xE1\x80\xC2\x62\x80\x63\x80\xBF\x64"),
            "a" + kFffd + kFffd + kFffd + "b" + kFffd + "c" + kFffd + kFffd + "d");
  EXPECT_EQ(ToValidUtf8("\xE2\x82"), kFffd);                      // truncated at the end
  EXPECT_EQ(ToValidUtf8("\xED\xA0\x80"), kFffd + kFffd + kFffd);  // ED A0: no subpart
  EXPECT_EQ(ToValidUtf8("fortran\xA1order"), "fortran" + kFffd + "order");
}

}  // namespace
}  // namespace lodge
