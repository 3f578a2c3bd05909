// WorkQueue<T>: a closable FIFO between producer threads and a set of consumer threads (the
// coordinator's background pool, the worker's compute threads). Pop() blocks until an item
// arrives or the queue is closed; once closed, Pop() returns nullopt at once, even with items
// still queued (consumers stop; ForEach can still reach the leftovers).
//
// Thread safety: every method may be called from any thread.
#ifndef LODGE_COMMON_BASE_WORK_QUEUE_H_
#define LODGE_COMMON_BASE_WORK_QUEUE_H_

#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <utility>

namespace lodge {

template <typename T>
class WorkQueue {
 public:
  // Wakes one consumer.
  void Push(T item) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      items_.push_back(std::move(item));
    }
    cv_.notify_one();
  }

  // The oldest item; nullopt once Close() was called.
  std::optional<T> Pop() {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return closed_ || !items_.empty(); });
    if (closed_) return std::nullopt;
    T item = std::move(items_.front());
    items_.pop_front();
    return item;
  }

  // Ends every Pop(), waiting or to come.
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
  }

  // fn(item) for each queued item, under the lock (fn must not touch the queue).
  template <typename Fn>
  void ForEach(Fn&& fn) {
    std::lock_guard<std::mutex> lock(mu_);
    for (T& item : items_) fn(item);
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool closed_ = false;  // guarded by mu_
  std::deque<T> items_;  // guarded by mu_
};

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_WORK_QUEUE_H_
