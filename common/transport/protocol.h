// Constants of the lodge.v1 wire protocol (proto/README.md). Every message on a lodge socket is
// a multipart ZeroMQ message [header, body] (a ROUTER sees [identity, header, body]):
//   header: the 7 bytes kProtocolHeader ("LODGE01": protocol name + 2-digit major version)
//   body:   one serialized lodge.v1 envelope message (WorkerToCoordinator, CoordinatorToWorker,
//           ClientRequest or ClientReply), at most max_message_bytes long.
#ifndef LODGE_COMMON_TRANSPORT_PROTOCOL_H_
#define LODGE_COMMON_TRANSPORT_PROTOCOL_H_

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace lodge::transport {

inline constexpr std::string_view kProtocolName = "LODGE";
inline constexpr std::string_view kProtocolHeader = "LODGE01";
inline constexpr uint32_t kProtocolVersion = 1;

// Default message size limit (proto/README.md §"Limits"). A segment task is ~170 KiB and a
// result ~140 KiB; a submitted song's features are T*35*4 bytes (a 10-minute song ~2.5 MiB).
inline constexpr size_t kDefaultMaxMessageBytes = size_t{64} << 20;
// ZMQ_MAXMSGSIZE is set this much above the application limit, so an over-limit message of
// moderate size is still read and rejected with a logged reason and an error reply, while a
// gigantic one is dropped by libzmq before it is buffered.
inline constexpr int64_t kZmqMaxMsgSlackBytes = int64_t{1} << 20;

// Paranoid Pirate defaults (zguide ch. 4): heartbeat every second, a peer is dead after
// kDefaultLiveness silent intervals; reconnect backoff doubles from 1 s up to 32 s.
inline constexpr int kDefaultHeartbeatMs = 1000;
inline constexpr int kDefaultLiveness = 3;
inline constexpr int kDefaultReconnectInitialMs = 1000;
inline constexpr int kDefaultReconnectMaxMs = 32000;

// READY capability of a worker that runs lodge.v1.GlobalTask (proto/README.md §5.7).
inline constexpr std::string_view kCapabilityGlobalTask = "global-task";

// ZAP domains that tell the ZAP handler which allow-list applies.
inline constexpr std::string_view kZapDomainWorkers = "lodge-workers";
inline constexpr std::string_view kZapDomainClients = "lodge-clients";

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_PROTOCOL_H_
