// FakeClock: a Clock that moves only when the test says so (heartbeat and deadline logic
// without sleeps). Thread safety: Advance() and Now() may race only in tests that never do so.
#ifndef LODGE_TESTS_CLUSTER_FAKE_CLOCK_H_
#define LODGE_TESTS_CLUSTER_FAKE_CLOCK_H_

#include "common/transport/clock.h"

namespace lodge::testing {

class FakeClock final : public transport::Clock {
 public:
  TimePoint Now() const override { return now_; }
  double WallSeconds() const override {
    return 1.7e9 + std::chrono::duration<double>(now_.time_since_epoch()).count();
  }
  void Advance(std::chrono::milliseconds d) { now_ += d; }

 private:
  TimePoint now_{std::chrono::hours(1)};
};

}  // namespace lodge::testing

#endif  // LODGE_TESTS_CLUSTER_FAKE_CLOCK_H_
