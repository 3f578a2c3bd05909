#include "tests/util/test_util.h"

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <system_error>

namespace lodge::testing {

CommandResult RunCommand(const std::string& binary, const std::string& args) {
  CommandResult r;
  const std::string cmd = ShellQuote(binary) + " " + args + " 2>&1";
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string ShellQuote(const std::string& s) { return "'" + s + "'"; }

// GCC 12 at -O3 reports a false -Wrestrict inside libstdc++ where `"w" + std::to_string(i)` is
// inlined into a large test body (GCC bug 105329, fixed in GCC 13); the tests build names here.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
std::string Numbered(const std::string& prefix, int64_t n) { return prefix + std::to_string(n); }
#pragma GCC diagnostic pop

std::string TestDataPath(const std::string& relative) {
  return std::string(LODGE_TEST_DATA_DIR) + "/" + relative;
}

namespace {

std::filesystem::path ProcessScratchRoot() {
  return std::filesystem::temp_directory_path() / ("lodge_test_" + std::to_string(::getpid()));
}

// Removes each test's scratch directory when the test ends (kept when it failed), and the
// process's root when the program ends. Registered by the first ScratchDir() call.
class ScratchCleaner : public ::testing::EmptyTestEventListener {
 public:
  // The directory of the running test (or "scratch" outside a test), created on first use.
  std::string DirFor(const ::testing::TestInfo* info) {
    std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "scratch";
    for (char& c : name)
      if (c == '/') c = '_';
    const std::filesystem::path dir = ProcessScratchRoot() / name;
    if (dir != current_) {
      std::filesystem::remove_all(dir);  // a stale one from a reused pid
      std::filesystem::create_directories(dir);
      current_ = dir;
    }
    return dir.string();
  }
  void OnTestEnd(const ::testing::TestInfo& info) override {
    if (current_.empty()) return;
    if (info.result() != nullptr && info.result()->Failed()) {
      std::fprintf(stderr, "scratch directory kept: %s\n", current_.c_str());
    } else {
      std::error_code ec;
      std::filesystem::remove_all(current_, ec);
    }
    current_.clear();
  }
  void OnTestProgramEnd(const ::testing::UnitTest&) override {
    std::error_code ec;
    std::filesystem::remove_all(ProcessScratchRoot() / "scratch", ec);
    std::filesystem::remove(ProcessScratchRoot(), ec);  // only if empty (failed tests' dirs stay)
  }

 private:
  std::filesystem::path current_;
};

ScratchCleaner& Cleaner() {
  // Owned by gtest's listener list once appended (it deletes its listeners at exit).
  static ScratchCleaner* cleaner = [] {
    auto* c = new ScratchCleaner;
    ::testing::UnitTest::GetInstance()->listeners().Append(c);
    return c;
  }();
  return *cleaner;
}

}  // namespace

std::string ScratchDir() {
  return Cleaner().DirFor(::testing::UnitTest::GetInstance()->current_test_info());
}

NpyArray LoadNpy(const std::string& relative) {
  auto a = ReadNpy(TestDataPath(relative));
  if (!a.ok()) {
    ADD_FAILURE() << a.status().ToString();
    return {};
  }
  return *std::move(a);
}

CompareResult Compare(const float* actual, const float* expected, int64_t n) {
  CompareResult r;
  for (int64_t i = 0; i < n; ++i) {
    const double e = std::abs(static_cast<double>(actual[i]) - expected[i]);
    if (std::isnan(e) || e > r.max_abs_err) {
      r.max_abs_err = std::isnan(e) ? INFINITY : e;
      r.worst_index = i;
    }
    r.max_abs_ref = std::max(r.max_abs_ref, std::abs(static_cast<double>(expected[i])));
  }
  return r;
}

static std::string MultiIndex(int64_t flat, const std::vector<int64_t>& shape) {
  std::vector<int64_t> idx(shape.size());
  for (size_t k = shape.size(); k-- > 0;) {
    idx[k] = shape[k] ? flat % shape[k] : 0;
    flat = shape[k] ? flat / shape[k] : 0;
  }
  std::ostringstream os;
  os << "[";
  for (size_t k = 0; k < idx.size(); ++k) os << (k ? ", " : "") << idx[k];
  os << "]";
  return os.str();
}

static ::testing::AssertionResult Judge(const std::string& what, const float* a, const float* b,
                                        const std::vector<int64_t>& shape, double tol,
                                        bool relative) {
  int64_t n = 1;
  for (auto d : shape) n *= d;
  const CompareResult r = Compare(a, b, n);
  const double err = relative ? r.rel_err() : r.max_abs_err;
  std::ostringstream os;
  os << what << ": max|err| = " << r.max_abs_err << ", max|ref| = " << r.max_abs_ref
     << ", rel = " << r.rel_err();
  if (r.worst_index >= 0)
    os << ", worst at " << MultiIndex(r.worst_index, shape) << " (actual " << a[r.worst_index]
       << ", expected " << b[r.worst_index] << ")";
  if (err <= tol) return ::testing::AssertionSuccess() << os.str();
  return ::testing::AssertionFailure()
         << os.str() << "; tolerance " << tol << (relative ? " (relative)" : " (absolute)");
}

::testing::AssertionResult RelativelyClose(const std::string& what, const float* a, const float* b,
                                           const std::vector<int64_t>& shape, double tol) {
  return Judge(what, a, b, shape, tol, true);
}
::testing::AssertionResult AbsolutelyClose(const std::string& what, const float* a, const float* b,
                                           const std::vector<int64_t>& shape, double tol) {
  return Judge(what, a, b, shape, tol, false);
}

}  // namespace lodge::testing
