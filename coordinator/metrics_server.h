// MetricsServer: a minimal HTTP/1.x server for the coordinator's Prometheus endpoint.
//
//   GET /metrics  -> 200, text/plain; version=0.0.4 (the `render` callback's text)
//   GET /healthz  -> 200 "ok" (the process is up; the Kubernetes liveness probe)
//   other paths   -> 404; methods other than GET/HEAD -> 405; a malformed request -> 400;
//   a request head over kMaxRequestBytes -> 431. Every reply closes the connection.
//
// Hostile clients: the server runs on its own thread with non-blocking sockets and poll(); a
// client gets kClientTimeout from its accept to send its request and read the reply, then it
// is dropped; at most kMaxClients connections are open (more are closed at accept). The server
// never touches the coordinator's state: `render` reads a snapshot (coordinator/metrics.h).
//
// Why hand-written: no HTTP server library in Debian 12 that fits this (prometheus-cpp's
// civetweb exposer is not packaged; libmicrohttpd would be a new dependency for two routes).
//
// Bind address: "HOST:PORT", "[IPV6]:PORT" or ":PORT" (all interfaces); PORT 0 picks a free
// port (endpoint() says which).
//
// Thread safety: Start()/Stop() from one thread; `render` is called on the server thread.
#ifndef LODGE_COORDINATOR_METRICS_SERVER_H_
#define LODGE_COORDINATOR_METRICS_SERVER_H_

#include <atomic>
#include <chrono>
#include <functional>
#include <string>
#include <thread>

#include "common/base/status.h"

namespace lodge::coordinator {

class MetricsServer {
 public:
  static constexpr size_t kMaxRequestBytes = 8192;
  static constexpr int kMaxClients = 64;
  static constexpr std::chrono::milliseconds kClientTimeout{5000};

  MetricsServer(std::string bind_address, std::function<std::string()> render,
                std::chrono::milliseconds client_timeout = kClientTimeout);
  ~MetricsServer();
  MetricsServer(const MetricsServer&) = delete;
  MetricsServer& operator=(const MetricsServer&) = delete;

  // Binds and starts the thread; an error names the bind address.
  Status Start();
  void Stop();
  // "host:port" actually bound (after Start()).
  const std::string& endpoint() const { return endpoint_; }

 private:
  void Run();

  const std::string bind_address_;
  const std::function<std::string()> render_;
  const std::chrono::milliseconds client_timeout_;
  std::string endpoint_;
  int listen_fd_ = -1;
  int wake_fds_[2] = {-1, -1};  // a pipe: Stop() writes, the thread's poll wakes
  std::thread thread_;
};

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_METRICS_SERVER_H_
