// HandshakeMonitor: the ZMTP handshake failures of one socket (zmq_socket_monitor), which
// libzmq otherwise keeps to itself. A CURVE server sees a non-CURVE peer or a peer that used a
// wrong server key as a failed handshake and a ZAP refusal as an authentication failure; a
// CURVE client sees the server's ZAP refusal as an authentication failure. Both sides log them
// (proto/README.md §8), and a worker refused by CURVE stops instead of retrying forever.
//
// The monitor's PAIR socket is polled by the thread that owns the monitored socket (Poll item
// `socket()`), then Drain() returns the events read. Only handshake failures are monitored.
//
// Thread safety: owned by the monitored socket's thread. Destroy before that socket.
#ifndef LODGE_COMMON_TRANSPORT_HANDSHAKE_MONITOR_H_
#define LODGE_COMMON_TRANSPORT_HANDSHAKE_MONITOR_H_

#include <memory>
#include <string>
#include <vector>
#include <zmq.hpp>

#include "common/base/status.h"

namespace lodge::transport {

struct HandshakeFailure {
  bool authentication = false;  // ZAP refused the peer (value: the ZAP status code)
  int value = 0;
  std::string endpoint;  // as libzmq reports it: the local endpoint the handshake was on
  std::string what;      // e.g. "CURVE authentication refused (ZAP status 400)"
};

class HandshakeMonitor {
 public:
  // `tag` makes the inproc endpoint unique per monitored socket.
  static StatusOr<std::unique_ptr<HandshakeMonitor>> Attach(zmq::context_t& context,
                                                            zmq::socket_t& monitored,
                                                            const std::string& tag);
  ~HandshakeMonitor();
  zmq::socket_t& socket() { return pair_; }
  std::vector<HandshakeFailure> Drain();

 private:
  HandshakeMonitor(zmq::socket_t& monitored, zmq::socket_t pair)
      : monitored_(monitored), pair_(std::move(pair)) {}
  zmq::socket_t& monitored_;
  zmq::socket_t pair_;
};

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_HANDSHAKE_MONITOR_H_
