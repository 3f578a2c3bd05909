// Forwarding header: Clock and SystemClock live in common/base/clock.h (namespace lodge); these
// aliases keep the transport spellings used by coordinator/ and worker/ compiling.
#ifndef LODGE_COMMON_TRANSPORT_CLOCK_H_
#define LODGE_COMMON_TRANSPORT_CLOCK_H_

#include "common/base/clock.h"

namespace lodge::transport {
using lodge::Clock;
using lodge::SystemClock;
}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_CLOCK_H_
