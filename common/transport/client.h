// CoordinatorClient: the client side of the client protocol (proto/README.md, "Client
// protocol"), used by the `lodge` job commands and the tests. One DEALER socket connected to
// the coordinator's client endpoint; Call() sends a ClientRequest and waits (poller with a
// deadline) for the ClientReply with the same request_id. A reply whose `error` is set is
// returned as that Status (codes 1:1); no reply before the deadline is Unavailable naming the
// endpoint.
//
// Thread safety: a client is used by one thread (it owns its socket).
#ifndef LODGE_COMMON_TRANSPORT_CLIENT_H_
#define LODGE_COMMON_TRANSPORT_CLIENT_H_

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <zmq.hpp>

#include "common/base/status.h"
#include "common/transport/curve.h"
#include "common/transport/protocol.h"
#include "lodge/v1/client.pb.h"

namespace lodge::transport {

// A job state as the `lodge` job commands and the coordinator's messages show it: the
// lodge.v1.JobState name without "JOB_" ("QUEUED", "RUNNING", "SUCCEEDED", "FAILED",
// "CANCELLED"), "UNKNOWN" for UNSPECIFIED or a value this build does not know. Static storage.
const char* JobStateName(v1::JobState state);

struct ClientOptions {
  std::string endpoint;    // e.g. tcp://host:5556
  int timeout_ms = 10000;  // per call
  size_t max_message_bytes = kDefaultMaxMessageBytes;
  std::string server_public_key;            // Z85; empty = no CURVE
  std::optional<CurveKeyPair> client_keys;  // required with server_public_key
};

class CoordinatorClient {
 public:
  // `context` must outlive the client.
  static StatusOr<std::unique_ptr<CoordinatorClient>> Connect(zmq::context_t& context,
                                                              ClientOptions options);
  StatusOr<v1::ClientReply> Call(v1::ClientRequest request);
  const std::string& endpoint() const { return options_.endpoint; }

 private:
  CoordinatorClient(zmq::socket_t socket, ClientOptions options)
      : socket_(std::move(socket)), options_(std::move(options)) {}
  zmq::socket_t socket_;
  ClientOptions options_;
  uint64_t next_request_id_ = 1;
};

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_CLIENT_H_
