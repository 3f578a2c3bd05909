// CurveZMQ security: key pairs, key files, socket set-up and the ZAP handler that admits only
// listed public keys (proto/README.md, "Security").
//
// Key files (written by `lodge keygen -o PREFIX`):
//   PREFIX.key  (mode 0600)  "public-key = <Z85 40 chars>\nsecret-key = <Z85 40 chars>\n"
//   PREFIX.pub               "public-key = <Z85 40 chars>\n"
// An allow-list file holds one Z85 public key per line (or the content of .pub files, which
// may be concatenated); a line starting with '#' is a comment ('#' is
// also a Z85 digit, so there are no trailing comments).
//
// ZapHandler runs its own thread owning a REP socket bound to inproc://zeromq.zap.01 of the
// given context (libzmq's ZAP endpoint; one handler per context). It must be started before any
// CURVE server socket of that context binds. Requests on domain kZapDomainWorkers are checked
// against the worker list, kZapDomainClients against the client list; a rejected key is
// logged with its Z85 text and the peer address.
//
// Thread safety: functions are thread-safe; a ZapHandler is started and stopped by one thread.
#ifndef LODGE_COMMON_TRANSPORT_CURVE_H_
#define LODGE_COMMON_TRANSPORT_CURVE_H_

#include <atomic>
#include <set>
#include <string>
#include <thread>
#include <zmq.hpp>

#include "common/base/status.h"

namespace lodge::transport {

struct CurveKeyPair {
  std::string public_key;  // Z85, 40 characters
  std::string secret_key;  // Z85, 40 characters
};

StatusOr<CurveKeyPair> GenerateCurveKeyPair();
// Writes PREFIX.key (0600 from its first byte: never readable by others, not even before its
// rename) and PREFIX.pub (0644), each atomically. ALREADY_EXISTS naming the file, and nothing
// written, if either exists, unless `overwrite`.
Status WriteCurveKeyFiles(const std::string& prefix, const CurveKeyPair& keys,
                          bool overwrite = false);
// Reads a .key file (both keys) or, with public_only, a .pub or .key file's public key.
StatusOr<CurveKeyPair> ReadCurveKeyFile(const std::string& path, bool public_only = false);
StatusOr<std::set<std::string>> ReadCurveAllowList(const std::string& path);

// Server side of a socket: our key pair; the socket's ZAP domain selects the allow-list.
Status ConfigureCurveServer(zmq::socket_t& socket, const CurveKeyPair& server_keys,
                            std::string_view zap_domain);
// Client side: the server's public key and our own key pair.
Status ConfigureCurveClient(zmq::socket_t& socket, const std::string& server_public_key,
                            const CurveKeyPair& client_keys);

class ZapHandler {
 public:
  ZapHandler(zmq::context_t& context, std::set<std::string> allowed_workers,
             std::set<std::string> allowed_clients);
  ~ZapHandler();  // stops the thread
  ZapHandler(const ZapHandler&) = delete;
  ZapHandler& operator=(const ZapHandler&) = delete;

  // Binds the ZAP endpoint and starts the thread; returns once bound.
  Status Start();
  int rejected_count() const { return rejected_.load(); }

 private:
  void Run(zmq::socket_t socket);

  zmq::context_t& context_;
  const std::set<std::string> allowed_workers_;
  const std::set<std::string> allowed_clients_;
  std::atomic<bool> stop_{false};
  std::atomic<int> rejected_{0};
  std::thread thread_;
};

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_CURVE_H_
