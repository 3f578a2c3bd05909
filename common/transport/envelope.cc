#include "common/transport/envelope.h"

#include <vector>
#include <zmq_addon.hpp>

#include "common/transport/protocol.h"

namespace lodge::transport {

std::string Printable(const std::string& text, size_t max_chars) {
  std::string out;
  for (unsigned char c : text) {
    if (out.size() >= max_chars) {
      out += "...";
      break;
    }
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  return out;
}

std::string PeerName(const std::string& identity) {
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  s.reserve(identity.size() * 2);
  for (unsigned char c : identity) {
    s += kHex[c >> 4];
    s += kHex[c & 15];
  }
  return s.empty() ? std::string("(no identity)") : s;
}

StatusOr<Envelope> ReceiveEnvelope(zmq::socket_t& socket, bool from_router, size_t max_bytes,
                                   std::string* identity_out) {
  std::vector<zmq::message_t> parts;
  try {
    const auto n =
        zmq::recv_multipart(socket, std::back_inserter(parts), zmq::recv_flags::dontwait);
    if (!n) return UnavailableError("no message ready");
  } catch (const zmq::error_t& e) {
    return UnavailableError(std::string("receive failed: ") + e.what());
  }
  Envelope env;
  size_t first = 0;
  if (from_router) {
    if (parts.empty()) return InvalidArgumentError("empty message");
    env.identity = parts[0].to_string();
    if (identity_out) *identity_out = env.identity;
    first = 1;
    if (parts.size() > 1) {
      try {
        env.peer_address = parts[1].gets("Peer-Address");
      } catch (const zmq::error_t&) {
        // No such property on this transport (inproc, ipc): left empty.
      }
    }
  }
  for (const auto& p : parts) env.total_bytes += p.size();
  const std::string peer = "peer " + PeerName(env.identity);
  if (parts.size() - first != 2) {
    return InvalidArgumentError("malformed message from " + peer + ": " +
                                std::to_string(parts.size() - first) +
                                " frames, expected 2 (header, body)");
  }
  const std::string_view header(static_cast<const char*>(parts[first].data()), parts[first].size());
  if (header != kProtocolHeader) {
    if (header.substr(0, kProtocolName.size()) == kProtocolName) {
      return UnimplementedError("unsupported protocol version '" + std::string(header) + "' from " +
                                peer + " (this side speaks " + std::string(kProtocolHeader) + ")");
    }
    return InvalidArgumentError("malformed message from " + peer + ": bad protocol header (" +
                                std::to_string(header.size()) + " bytes)");
  }
  if (parts[first + 1].size() > max_bytes) {
    return ResourceExhaustedError("message from " + peer + " is " +
                                  std::to_string(parts[first + 1].size()) +
                                  " bytes, over the limit of " + std::to_string(max_bytes));
  }
  env.body = parts[first + 1].to_string();
  return env;
}

Status ParseEnvelopeBody(const std::string& body, google::protobuf::MessageLite* msg,
                         const std::string& peer) {
  if (!msg->ParseFromString(body)) {
    return InvalidArgumentError("malformed " + msg->GetTypeName() + " from " + peer +
                                " (protobuf parse failed, " + std::to_string(body.size()) +
                                " bytes)");
  }
  return OkStatus();
}

Status SendEnvelope(zmq::socket_t& socket, const std::string* identity,
                    const google::protobuf::MessageLite& msg, size_t max_bytes) {
  const size_t size = msg.ByteSizeLong();
  if (size > max_bytes) {
    return ResourceExhaustedError(msg.GetTypeName() + " of " + std::to_string(size) +
                                  " bytes is over the message limit of " +
                                  std::to_string(max_bytes) + " bytes (--max-message-mb)");
  }
  std::string body;
  if (!msg.SerializeToString(&body))
    return InternalError("could not serialize " + msg.GetTypeName());
  try {
    if (identity != nullptr) {
      if (!socket.send(zmq::buffer(*identity),
                       zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
        return UnavailableError("peer " + PeerName(*identity) + " cannot take messages");
      }
    }
    if (!socket.send(zmq::buffer(kProtocolHeader),
                     zmq::send_flags::sndmore | zmq::send_flags::dontwait)) {
      return UnavailableError("socket cannot take messages");
    }
    zmq::message_t payload(body.data(), body.size());
    if (!socket.send(payload, zmq::send_flags::dontwait)) {
      return UnavailableError("socket cannot take messages");
    }
  } catch (const zmq::error_t& e) {
    // EHOSTUNREACH with ZMQ_ROUTER_MANDATORY: the peer is gone.
    return UnavailableError(
        std::string("send to ") +
        (identity ? "peer " + PeerName(*identity) : std::string("coordinator")) +
        " failed: " + e.what());
  }
  return OkStatus();
}

}  // namespace lodge::transport
