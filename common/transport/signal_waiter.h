// SignalWaiter: turns SIGTERM/SIGINT into a callback on a dedicated thread, for the
// coordinator and worker executables (clean shutdown). Construct it in main() before any other
// thread starts: it blocks the two signals in the calling thread, so every thread created later
// inherits the mask and only the waiter's sigtimedwait() sees them.
//
// Thread safety: construct and destroy on the main thread; the callback runs on the waiter's
// thread, at most once.
#ifndef LODGE_COMMON_TRANSPORT_SIGNAL_WAITER_H_
#define LODGE_COMMON_TRANSPORT_SIGNAL_WAITER_H_

#include <signal.h>

#include <atomic>
#include <ctime>
#include <functional>
#include <thread>

namespace lodge::transport {

class SignalWaiter {
 public:
  explicit SignalWaiter(std::function<void(int)> on_signal) : on_signal_(std::move(on_signal)) {
    sigemptyset(&set_);
    sigaddset(&set_, SIGTERM);
    sigaddset(&set_, SIGINT);
    pthread_sigmask(SIG_BLOCK, &set_, nullptr);
    thread_ = std::thread([this] {
      const timespec tick{0, kTickNs};
      while (!done_) {
        const int sig = sigtimedwait(&set_, nullptr, &tick);
        if (sig > 0) {
          on_signal_(sig);
          return;
        }
      }
    });
  }
  ~SignalWaiter() {
    done_ = true;
    thread_.join();
  }
  SignalWaiter(const SignalWaiter&) = delete;
  SignalWaiter& operator=(const SignalWaiter&) = delete;

 private:
  static constexpr long kTickNs = 100'000'000;  // how often the thread checks done_
  sigset_t set_;
  std::function<void(int)> on_signal_;
  std::atomic<bool> done_{false};
  std::thread thread_;
};

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_SIGNAL_WAITER_H_
