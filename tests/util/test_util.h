// Shared test helpers: test-data paths, golden array loading, and tensor comparison that reports
// where and by how much two arrays differ.
#ifndef LODGE_TESTS_UTIL_TEST_UTIL_H_
#define LODGE_TESTS_UTIL_TEST_UTIL_H_

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <vector>

#include "common/base/npy.h"

namespace lodge::testing {

// <repo>/tests/data/<relative>.
std::string TestDataPath(const std::string& relative);
// The running test's own scratch directory, <tmp>/lodge_test_<pid>/<Suite>.<Test>: created empty
// by the test's first call (later calls in the same test return the same directory, contents
// kept) and removed when the test ends, unless it failed (then kept, and its path printed).
// Outside a test: <tmp>/lodge_test_<pid>/scratch, removed when the test program ends.
std::string ScratchDir();

// The outcome of a command run by RunCommand.
struct CommandResult {
  int exit_code = -1;  // -1: could not run, or killed by a signal
  std::string output;  // stdout + stderr
};
// Runs `'binary' args` through /bin/sh (args already quoted, e.g. with ShellQuote) and
// captures stdout and stderr.
CommandResult RunCommand(const std::string& binary, const std::string& args);
// s in single quotes for /bin/sh (s must not contain a single quote).
std::string ShellQuote(const std::string& s);
// prefix followed by n: process names such as "w0", "r1" (out of line: see test_util.cc).
std::string Numbered(const std::string& prefix, int64_t n);

// Reads tests/data/<relative> as .npy; fails the test (ADD_FAILURE) and returns empty on error.
NpyArray LoadNpy(const std::string& relative);

struct CompareResult {
  double max_abs_err = 0;    // max |a - b|
  double max_abs_ref = 0;    // max |b|
  int64_t worst_index = -1;  // flat index of max |a - b|
  double rel_err() const { return max_abs_ref > 0 ? max_abs_err / max_abs_ref : max_abs_err; }
};
CompareResult Compare(const float* actual, const float* expected, int64_t n);

// gtest assertion: max|a-b| / max|b| <= rel_tol. On failure names `what`, the worst index
// (as a multi-index of `shape`), both values, and the errors.
::testing::AssertionResult RelativelyClose(const std::string& what, const float* actual,
                                           const float* expected, const std::vector<int64_t>& shape,
                                           double rel_tol);
// gtest assertion: max|a-b| <= abs_tol.
::testing::AssertionResult AbsolutelyClose(const std::string& what, const float* actual,
                                           const float* expected, const std::vector<int64_t>& shape,
                                           double abs_tol);

}  // namespace lodge::testing

#endif  // LODGE_TESTS_UTIL_TEST_UTIL_H_
