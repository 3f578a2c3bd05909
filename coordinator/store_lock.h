// StoreLock: one coordinator per job store. Two coordinators on one --store resumed the same
// jobs and computed their windows twice, so a coordinator takes an exclusive flock(2) on
// "<store>.lock" (a separate file: closing any descriptor of the database itself would drop
// SQLite's own POSIX locks) before it opens the store, writes its pid there, and holds the
// lock for its lifetime; the kernel releases it when the process ends, however it ends (kill
// -9 included), so a stale lock file never blocks a restart. ":memory:" needs no lock.
//
// Thread safety: an owned resource; not shared.
#ifndef LODGE_COORDINATOR_STORE_LOCK_H_
#define LODGE_COORDINATOR_STORE_LOCK_H_

#include <memory>
#include <string>

#include "common/base/file_util.h"
#include "common/base/status.h"

namespace lodge::coordinator {

class StoreLock {
 public:
  // FAILED_PRECONDITION naming the store, the lock file and the holder's pid when another
  // process holds it; the open error otherwise.
  static StatusOr<std::unique_ptr<StoreLock>> Acquire(const std::string& store_path);
  const std::string& path() const { return path_; }

 private:
  StoreLock(UniqueFd fd, std::string path) : fd_(std::move(fd)), path_(std::move(path)) {}
  UniqueFd fd_;
  std::string path_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_STORE_LOCK_H_
