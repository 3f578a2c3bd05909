// LODGE_CHECK: invariants of our own code. A failed check is a bug, not bad input: it prints
// the condition, the location and a printf-style message to stderr and aborts. Bad input is
// reported with a Status (common/base/status.h) instead.
#ifndef LODGE_COMMON_BASE_CHECK_H_
#define LODGE_COMMON_BASE_CHECK_H_

#include <cstdio>
#include <cstdlib>

namespace lodge::internal {
[[noreturn]] inline void CheckFailed(const char* cond, const char* file, int line,
                                     const char* msg) {
  std::fprintf(stderr, "%s:%d: LODGE_CHECK(%s) failed: %s\n", file, line, cond, msg);
  std::abort();
}
}  // namespace lodge::internal

#define LODGE_CHECK(cond, ...)                                                           \
  do {                                                                                   \
    if (!(cond)) [[unlikely]] {                                                          \
      char lodge_check_buf_[512] = "";                                                   \
      __VA_OPT__(std::snprintf(lodge_check_buf_, sizeof lodge_check_buf_, __VA_ARGS__);) \
      ::lodge::internal::CheckFailed(#cond, __FILE__, __LINE__, lodge_check_buf_);       \
    }                                                                                    \
  } while (0)

#endif  // LODGE_COMMON_BASE_CHECK_H_
