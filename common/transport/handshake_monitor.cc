#include "common/transport/handshake_monitor.h"

#include <cstdio>
#include <cstring>

namespace lodge::transport {
namespace {

constexpr int kEvents = ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL |
                        ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;

std::string Describe(uint16_t event, uint32_t value) {
  char buf[192];
  if (event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH) {
    std::snprintf(buf, sizeof buf, "CURVE authentication refused (ZAP status %u)", value);
  } else if (event == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL) {
    const bool mechanism = value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH;
    std::snprintf(buf, sizeof buf, "handshake failed: %s (ZMTP protocol error 0x%x)",
                  mechanism ? "security mechanism mismatch (a non-CURVE peer?)"
                            : "malformed or undecryptable handshake (a wrong server key?)",
                  value);
  } else {
    std::snprintf(buf, sizeof buf, "handshake failed (errno %u: %s)", value,
                  std::strerror(static_cast<int>(value)));
  }
  return buf;
}

}  // namespace

StatusOr<std::unique_ptr<HandshakeMonitor>> HandshakeMonitor::Attach(zmq::context_t& context,
                                                                     zmq::socket_t& monitored,
                                                                     const std::string& tag) {
  char endpoint[96];
  std::snprintf(endpoint, sizeof endpoint, "inproc://lodge-monitor-%p-%s",
                static_cast<void*>(monitored.handle()), tag.c_str());
  if (zmq_socket_monitor(monitored.handle(), endpoint, kEvents) != 0) {
    return InternalError(std::string("zmq_socket_monitor ") + endpoint + ": " +
                         zmq_strerror(zmq_errno()));
  }
  try {
    zmq::socket_t pair(context, zmq::socket_type::pair);
    pair.set(zmq::sockopt::linger, 0);
    pair.connect(endpoint);
    return std::unique_ptr<HandshakeMonitor>(new HandshakeMonitor(monitored, std::move(pair)));
  } catch (const zmq::error_t& e) {
    (void)zmq_socket_monitor(monitored.handle(), nullptr, 0);
    return InternalError(std::string("monitor ") + endpoint + ": " + e.what());
  }
}

HandshakeMonitor::~HandshakeMonitor() {
  if (monitored_.handle() != nullptr) (void)zmq_socket_monitor(monitored_.handle(), nullptr, 0);
}

std::vector<HandshakeFailure> HandshakeMonitor::Drain() {
  std::vector<HandshakeFailure> out;
  for (;;) {
    zmq::message_t event, address;
    try {
      if (!pair_.recv(event, zmq::recv_flags::dontwait)) break;
      if (!event.more() || !pair_.recv(address, zmq::recv_flags::dontwait)) break;
    } catch (const zmq::error_t&) {
      break;
    }
    if (event.size() < 6) continue;
    uint16_t id;
    uint32_t value;
    std::memcpy(&id, event.data(), sizeof id);
    std::memcpy(&value, static_cast<const char*>(event.data()) + 2, sizeof value);
    HandshakeFailure f;
    f.authentication = id == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;
    f.value = static_cast<int>(value);
    f.endpoint = address.to_string();
    f.what = Describe(id, value);
    out.push_back(std::move(f));
  }
  return out;
}

}  // namespace lodge::transport
