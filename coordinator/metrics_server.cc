#include "coordinator/metrics_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <exception>
#include <vector>

#include "common/base/logging.h"

namespace lodge::coordinator {
namespace {

constexpr int kListenBacklog = 16;
constexpr size_t kReadChunk = 2048;

struct Client {
  int fd = -1;
  std::string in, out;
  size_t sent = 0;
  std::chrono::steady_clock::time_point deadline;
};

void SetNonBlocking(int fd) { ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL, 0) | O_NONBLOCK); }

std::string Reply(int code, const char* reason, const std::string& type, const std::string& body,
                  bool head_only) {
  std::string r = "HTTP/1.1 " + std::to_string(code) + " " + reason + "\r\n";
  r += "Content-Type: " + type + "\r\nContent-Length: " + std::to_string(body.size()) +
       "\r\nConnection: close\r\n\r\n";
  if (!head_only) r += body;
  return r;
}

// Splits "host:port" / "[v6]:port" / ":port".
Status SplitHostPort(const std::string& address, std::string* host, std::string* port) {
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon + 1 == address.size()) {
    return InvalidArgumentError("--metrics-bind " + address + ": expected HOST:PORT");
  }
  *host = address.substr(0, colon);
  *port = address.substr(colon + 1);
  if (host->size() >= 2 && host->front() == '[' && host->back() == ']') {
    *host = host->substr(1, host->size() - 2);
  }
  if (*host == "*") host->clear();
  for (char c : *port) {
    if (c < '0' || c > '9') return InvalidArgumentError("--metrics-bind " + address + ": bad port");
  }
  return OkStatus();
}

}  // namespace

MetricsServer::MetricsServer(std::string bind_address, std::function<std::string()> render,
                             std::chrono::milliseconds client_timeout)
    : bind_address_(std::move(bind_address)),
      render_(std::move(render)),
      client_timeout_(client_timeout) {}

MetricsServer::~MetricsServer() {
  Stop();
  if (listen_fd_ >= 0) ::close(listen_fd_);
  for (int fd : wake_fds_) {
    if (fd >= 0) ::close(fd);
  }
}

Status MetricsServer::Start() {
  std::string host, port;
  LODGE_RETURN_IF_ERROR(SplitHostPort(bind_address_, &host, &port));
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
  addrinfo* res = nullptr;
  const int gai = ::getaddrinfo(host.empty() ? nullptr : host.c_str(), port.c_str(), &hints, &res);
  if (gai != 0) {
    return InvalidArgumentError("--metrics-bind " + bind_address_ + ": " + ::gai_strerror(gai));
  }
  std::string last_error = "no address";
  for (addrinfo* a = res; a != nullptr && listen_fd_ < 0; a = a->ai_next) {
    int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    int one = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    if (::bind(fd, a->ai_addr, a->ai_addrlen) == 0 && ::listen(fd, kListenBacklog) == 0) {
      listen_fd_ = fd;
    } else {
      last_error = std::strerror(errno);
      ::close(fd);
    }
  }
  ::freeaddrinfo(res);
  if (listen_fd_ < 0) {
    return UnavailableError("--metrics-bind " + bind_address_ + ": cannot bind: " + last_error);
  }
  SetNonBlocking(listen_fd_);
  sockaddr_storage ss{};
  socklen_t len = sizeof ss;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&ss), &len);
  char name[INET6_ADDRSTRLEN] = "?";
  int bound_port = 0;
  if (ss.ss_family == AF_INET) {
    auto* in = reinterpret_cast<sockaddr_in*>(&ss);
    ::inet_ntop(AF_INET, &in->sin_addr, name, sizeof name);
    bound_port = ntohs(in->sin_port);
    endpoint_ = std::string(name) + ":" + std::to_string(bound_port);
  } else {
    auto* in6 = reinterpret_cast<sockaddr_in6*>(&ss);
    ::inet_ntop(AF_INET6, &in6->sin6_addr, name, sizeof name);
    bound_port = ntohs(in6->sin6_port);
    endpoint_ = "[" + std::string(name) + "]:" + std::to_string(bound_port);
  }
  if (::pipe2(wake_fds_, O_CLOEXEC | O_NONBLOCK) != 0) {
    return InternalError(std::string("metrics server pipe: ") + std::strerror(errno));
  }
  thread_ = std::thread([this] {
    try {
      Run();
    } catch (const std::exception& e) {
      GetLogger("coordinator")->error("metrics server stopped: {}", e.what());
    }
  });
  return OkStatus();
}

void MetricsServer::Stop() {
  if (!thread_.joinable()) return;
  const char b = 's';
  (void)!::write(wake_fds_[1], &b, 1);
  thread_.join();
}

void MetricsServer::Run() {
  auto log = GetLogger("coordinator");
  std::vector<Client> clients;
  auto respond = [&](Client& c) {
    const size_t end = c.in.find("\r\n\r\n");
    const std::string line = c.in.substr(0, c.in.find("\r\n"));
    const size_t sp1 = line.find(' ');
    const size_t sp2 = sp1 == std::string::npos ? sp1 : line.find(' ', sp1 + 1);
    if (end == std::string::npos || sp2 == std::string::npos ||
        line.compare(sp2 + 1, 5, "HTTP/") != 0) {
      c.out = Reply(400, "Bad Request", "text/plain", "bad request\n", false);
      return;
    }
    const std::string method = line.substr(0, sp1);
    std::string path = line.substr(sp1 + 1, sp2 - sp1 - 1);
    path = path.substr(0, path.find('?'));
    const bool head = method == "HEAD";
    if (method != "GET" && !head) {
      c.out = Reply(405, "Method Not Allowed", "text/plain", "GET only\n", false);
    } else if (path == "/metrics") {
      c.out = Reply(200, "OK", "text/plain; version=0.0.4; charset=utf-8", render_(), head);
    } else if (path == "/healthz") {
      c.out = Reply(200, "OK", "text/plain", "ok\n", head);
    } else {
      c.out = Reply(404, "Not Found", "text/plain", "try /metrics\n", head);
    }
  };
  while (true) {
    std::vector<pollfd> fds = {{wake_fds_[0], POLLIN, 0}, {listen_fd_, POLLIN, 0}};
    auto now = std::chrono::steady_clock::now();
    auto wait = client_timeout_;
    for (const Client& c : clients) {
      fds.push_back({c.fd, static_cast<short>(c.out.empty() ? POLLIN : POLLOUT), 0});
      wait =
          std::min(wait, std::chrono::duration_cast<std::chrono::milliseconds>(c.deadline - now));
    }
    const int n =
        ::poll(fds.data(), fds.size(), static_cast<int>(std::max<int64_t>(0, wait.count()) + 1));
    if (n < 0 && errno != EINTR) {
      log->error("metrics server poll: {}", std::strerror(errno));
      break;
    }
    if (fds[0].revents != 0) break;  // Stop()
    now = std::chrono::steady_clock::now();
    std::vector<Client> keep;
    for (size_t i = 0; i < clients.size(); ++i) {
      Client& c = clients[i];
      const short ev = fds[i + 2].revents;
      bool close_it = now >= c.deadline || (ev & (POLLERR | POLLNVAL)) != 0;
      if (!close_it && c.out.empty() && (ev & (POLLIN | POLLHUP)) != 0) {
        char buf[kReadChunk];
        const ssize_t r = ::recv(c.fd, buf, sizeof buf, 0);
        if (r == 0 || (r < 0 && errno != EAGAIN && errno != EINTR)) {
          close_it = true;
        } else if (r > 0) {
          c.in.append(buf, static_cast<size_t>(r));
          if (c.in.find("\r\n\r\n") != std::string::npos) {
            respond(c);
          } else if (c.in.size() > kMaxRequestBytes) {
            c.out = Reply(431, "Request Header Fields Too Large", "text/plain",
                          "request over " + std::to_string(kMaxRequestBytes) + " bytes\n", false);
          }
        }
      } else if (!close_it && !c.out.empty() && (ev & POLLOUT) != 0) {
        const ssize_t w = ::send(c.fd, c.out.data() + c.sent, c.out.size() - c.sent, MSG_NOSIGNAL);
        if (w < 0 && errno != EAGAIN && errno != EINTR) close_it = true;
        if (w > 0) c.sent += static_cast<size_t>(w);
        if (c.sent == c.out.size()) close_it = true;
      }
      if (close_it) {
        ::close(c.fd);
      } else {
        keep.push_back(std::move(c));
      }
    }
    clients = std::move(keep);
    if (fds[1].revents & POLLIN) {
      while (true) {
        const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) break;
        if (static_cast<int>(clients.size()) >= kMaxClients) {
          ::close(fd);
          continue;
        }
        clients.push_back({fd, {}, {}, 0, now + client_timeout_});
      }
    }
  }
  for (Client& c : clients) ::close(c.fd);
}

}  // namespace lodge::coordinator
