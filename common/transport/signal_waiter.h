// Forwarding header: SignalWaiter and StopOnSignal live in common/base/signal_waiter.h
// (namespace lodge); these aliases keep the transport spellings used by the executables compiling.
#ifndef LODGE_COMMON_TRANSPORT_SIGNAL_WAITER_H_
#define LODGE_COMMON_TRANSPORT_SIGNAL_WAITER_H_

#include "common/base/signal_waiter.h"

namespace lodge::transport {
using lodge::SignalWaiter;
using lodge::StopOnSignal;
}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_SIGNAL_WAITER_H_
