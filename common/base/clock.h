// Clock: the time source of heartbeat, deadline and backoff logic, injected so tests can step
// time instead of sleeping. SystemClock reads std::chrono::steady_clock (monotonic) for
// intervals and system_clock for wall times shown to users.
//
// Thread safety: SystemClock is stateless and thread-safe; fakes document their own rules.
#ifndef LODGE_COMMON_BASE_CLOCK_H_
#define LODGE_COMMON_BASE_CLOCK_H_

#include <chrono>

namespace lodge {

class Clock {
 public:
  using TimePoint = std::chrono::steady_clock::time_point;
  virtual ~Clock() = default;
  // Monotonic time for intervals and deadlines.
  virtual TimePoint Now() const = 0;
  // Seconds since the Unix epoch, for timestamps stored and shown (job AGE).
  virtual double WallSeconds() const = 0;
};

class SystemClock final : public Clock {
 public:
  TimePoint Now() const override { return std::chrono::steady_clock::now(); }
  double WallSeconds() const override {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
        .count();
  }
};

}  // namespace lodge

#endif  // LODGE_COMMON_BASE_CLOCK_H_
