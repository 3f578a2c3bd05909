// SignalWaiter: turns SIGTERM/SIGINT into a callback on a dedicated thread, for the
// coordinator and worker executables (clean shutdown). Construct it in main() before any other
// thread starts: it blocks the two signals in the calling thread, so every thread created later
// inherits the mask and only the waiter's sigtimedwait() sees them.
//
// Thread safety: construct and destroy on the main thread; the callback runs on the waiter's
// thread, at most once.
#ifndef LODGE_COMMON_BASE_SIGNAL_WAITER_H_
#define LODGE_COMMON_BASE_SIGNAL_WAITER_H_

#include <signal.h>

#include <atomic>
#include <ctime>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

#include "common/base/status.h"

namespace lodge {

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

// StopOnSignal: SIGTERM/SIGINT -> Stop() of whatever the executable is running. Construct it in
// main() before any other thread starts (it owns a SignalWaiter). `on_signal` runs first (e.g. a
// log line). Arm(stop) registers the stop function and returns a guard that unregisters it when
// destroyed, so declare the guard after the object it stops; Arm() returns an empty guard
// (armed() == false) when a signal already arrived, and the caller should then exit.
class StopOnSignal {
 public:
  class Guard {
   public:
    ~Guard() {
      if (owner_) owner_->Disarm();
    }
    Guard(Guard&& other) noexcept : owner_(std::exchange(other.owner_, nullptr)) {}
    Guard(const Guard&) = delete;
    Guard& operator=(const Guard&) = delete;
    Guard& operator=(Guard&&) = delete;
    bool armed() const { return owner_ != nullptr; }

   private:
    friend class StopOnSignal;
    explicit Guard(StopOnSignal* owner) : owner_(owner) {}
    StopOnSignal* owner_;
  };

  explicit StopOnSignal(std::function<void(int)> on_signal)
      : on_signal_(std::move(on_signal)), waiter_([this](int sig) {
          on_signal_(sig);
          std::lock_guard<std::mutex> lock(mu_);
          signalled_ = true;
          if (stop_) stop_();
        }) {}

  [[nodiscard]] Guard Arm(std::function<void()> stop) {
    std::lock_guard<std::mutex> lock(mu_);
    if (signalled_) return Guard(nullptr);
    stop_ = std::move(stop);
    return Guard(this);
  }

  // The executables' whole run of a service (Coordinator, Worker: Start(), Stop() from any
  // thread, Wait()): arms Stop(), starts it, calls `on_started` (may be null), waits for its
  // end. OK without starting when a signal came first.
  template <typename Service>
  Status RunUntilStopped(Service& service, const std::function<void()>& on_started = nullptr) {
    const Guard armed = Arm([&service] { service.Stop(); });
    if (!armed.armed()) return OkStatus();
    LODGE_RETURN_IF_ERROR(service.Start());
    if (on_started) on_started();
    return service.Wait();
  }

 private:
  void Disarm() {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = nullptr;
  }
  std::function<void(int)> on_signal_;
  std::mutex mu_;
  std::function<void()> stop_;  // guarded by mu_
  bool signalled_ = false;      // guarded by mu_
  SignalWaiter waiter_;         // last: its thread uses the members above
};

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_SIGNAL_WAITER_H_
