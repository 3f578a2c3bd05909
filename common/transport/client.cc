#include "common/transport/client.h"

#include <chrono>

#include "common/transport/envelope.h"
#include "common/transport/status_convert.h"

namespace lodge::transport {

const char* JobStateName(v1::JobState state) {
  if (state == v1::JOB_STATE_UNSPECIFIED || !v1::JobState_IsValid(state)) return "UNKNOWN";
  const std::string& name = v1::JobState_Name(state);  // generated: lives as long as the program
  return name.c_str() + (name.rfind("JOB_", 0) == 0 ? 4 : 0);
}

StatusOr<std::unique_ptr<CoordinatorClient>> CoordinatorClient::Connect(zmq::context_t& context,
                                                                        ClientOptions options) {
  if (options.endpoint.empty()) {
    return InvalidArgumentError("no coordinator address (--coordinator or LODGE_COORDINATOR)");
  }
  try {
    zmq::socket_t socket(context, zmq::socket_type::dealer);
    socket.set(zmq::sockopt::linger, 0);
    socket.set(zmq::sockopt::maxmsgsize,
               static_cast<int64_t>(options.max_message_bytes) + kZmqMaxMsgSlackBytes);
    if (!options.server_public_key.empty()) {
      if (!options.client_keys) {
        return InvalidArgumentError("a coordinator CURVE key needs a client key pair (--key)");
      }
      LODGE_RETURN_IF_ERROR(
          ConfigureCurveClient(socket, options.server_public_key, *options.client_keys));
    }
    socket.connect(options.endpoint);
    return std::unique_ptr<CoordinatorClient>(
        new CoordinatorClient(std::move(socket), std::move(options)));
  } catch (const zmq::error_t& e) {
    return InvalidArgumentError("coordinator address '" + options.endpoint + "': " + e.what());
  }
}

StatusOr<v1::ClientReply> CoordinatorClient::Call(v1::ClientRequest request) {
  const uint64_t id = next_request_id_++;
  request.set_request_id(id);
  LODGE_RETURN_IF_ERROR(SendEnvelope(socket_, nullptr, request, options_.max_message_bytes)
                            .WithContext(options_.endpoint));
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.timeout_ms);
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      return UnavailableError("no reply from coordinator " + options_.endpoint + " within " +
                              std::to_string(options_.timeout_ms) + " ms");
    }
    zmq::pollitem_t item{socket_.handle(), 0, ZMQ_POLLIN, 0};
    try {
      if (zmq::poll(&item, 1, left) == 0) continue;
    } catch (const zmq::error_t& e) {
      return UnavailableError(std::string("poll: ") + e.what());
    }
    auto env = ReceiveEnvelope(socket_, /*from_router=*/false, options_.max_message_bytes);
    if (!env.ok()) return env.status().WithContext("reply from " + options_.endpoint);
    v1::ClientReply reply;
    LODGE_RETURN_IF_ERROR(ParseEnvelopeBody(env->body, &reply, "coordinator " + options_.endpoint));
    if (reply.request_id() != id) continue;  // a late reply to an earlier, timed-out call
    if (reply.has_error() && reply.error().code() != v1::OK) {
      return StatusFromProto(reply.error());
    }
    return reply;
  }
}

}  // namespace lodge::transport
