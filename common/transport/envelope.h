// Multipart framing over cppzmq (proto/README.md, "Frames").
//
//   DEALER sends / receives   [header, body]
//   ROUTER receives / sends   [identity, header, body]
//
// ReceiveEnvelope reads every part of one message (so a malformed message never desyncs the
// socket) and validates it: frame count, protocol header (an unknown "LODGExx" version is
// Unimplemented, anything else InvalidArgument) and body size (ResourceExhausted over
// max_bytes). ParseEnvelopeBody parses the protobuf body; a body whose `oneof kind` is unset
// (an unknown message type from a newer or broken peer) is InvalidArgument. Errors name the
// peer. cppzmq exceptions are caught here and returned as Status.
//
// Thread safety: functions act on the socket passed in, which the caller's thread owns.
#ifndef LODGE_COMMON_TRANSPORT_ENVELOPE_H_
#define LODGE_COMMON_TRANSPORT_ENVELOPE_H_

#include <google/protobuf/message_lite.h>

#include <cstddef>
#include <string>
#include <zmq.hpp>

#include "common/base/status.h"

namespace lodge::transport {

struct Envelope {
  std::string identity;  // ROUTER only: the peer's routing id (binary)
  // ROUTER only: the peer's ZMQ "Peer-Address" metadata (the remote IP for tcp://); "" where
  // the transport has none (inproc://, ipc://).
  std::string peer_address;
  std::string body;  // serialized protobuf
  size_t total_bytes = 0;
};

// A printable name for a ROUTER identity (hex), for logs and errors.
std::string PeerName(const std::string& identity);
// A peer-supplied text (a worker's name, a song name) made safe for one log line: bytes
// outside printable ASCII become '?', and it is cut to `max_chars` (with "...").
std::string Printable(const std::string& text, size_t max_chars = 64);

// Receives one message without blocking (call when the poller says the socket is readable).
// Returns NotFound-free results: Unavailable if nothing was there (EAGAIN). On a validation
// error the message has been consumed and `*identity_out` (if given) holds the sender, so the
// caller can reply with the error.
StatusOr<Envelope> ReceiveEnvelope(zmq::socket_t& socket, bool from_router, size_t max_bytes,
                                   std::string* identity_out = nullptr);

// Parses `body` into `msg`; InvalidArgument naming `peer` if it does not parse.
Status ParseEnvelopeBody(const std::string& body, google::protobuf::MessageLite* msg,
                         const std::string& peer);

// Sends [identity?, header, body]. Does not block: a full pipe (peer gone, HWM) is
// Unavailable. `identity` == nullptr for DEALER sockets. A body over `max_bytes` (the peers'
// agreed --max-message-mb) is not sent but ResourceExhausted, naming both sizes: the peer
// would drop it unseen (ZMQ_MAXMSGSIZE), so the sender is the one that can say why.
Status SendEnvelope(zmq::socket_t& socket, const std::string* identity,
                    const google::protobuf::MessageLite& msg, size_t max_bytes);

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_ENVELOPE_H_
