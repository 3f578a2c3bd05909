// The coordinator's metrics: exposition text (histogram buckets, label escaping, duplicate
// worker names), segment timing with a FakeClock, and the HTTP server against hostile clients
// (slow, oversize, garbage, wrong method) -- over real loopback sockets, bound to port 0.
#include "coordinator/metrics.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <string>

#include "coordinator/metrics_server.h"
#include "tests/cluster/fake_clock.h"

namespace lodge::coordinator {
namespace {

constexpr int kIoTimeoutMs = 5000;

bool Contains(const std::string& text, const std::string& line) {
  return text.find(line) != std::string::npos;
}

TEST(HistogramTest, RendersCumulativeBucketsSumAndCount) {
  Histogram h({1, 5});
  h.Observe(0.5);
  h.Observe(1);  // le is inclusive
  h.Observe(3);
  h.Observe(100);  // +Inf only
  std::string out;
  h.Render("x_seconds", "help text", &out);
  EXPECT_EQ(out,
            "# HELP lodge_x_seconds help text\n# TYPE lodge_x_seconds histogram\n"
            "lodge_x_seconds_bucket{le=\"1\"} 2\nlodge_x_seconds_bucket{le=\"5\"} 3\n"
            "lodge_x_seconds_bucket{le=\"+Inf\"} 4\nlodge_x_seconds_sum 104.5\n"
            "lodge_x_seconds_count 4\n");
}

TEST(CoordinatorMetricsTest, RendersSnapshotWithEscapedWorkerLabels) {
  CoordinatorMetrics m(":memory:");
  MetricsSnapshot s;
  s.jobs = {1, 2, 3, 0, 5};
  s.segments_queued = 7;
  s.segments_running = 2;
  s.segments_done = 11;
  s.workers.push_back({"node\"1\\\n", 2, 1, 9, 0.25});
  m.Publish(s);
  const std::string text = m.Render();
  EXPECT_TRUE(Contains(text, "lodge_jobs{state=\"running\"} 2\n")) << text;
  EXPECT_TRUE(Contains(text, "lodge_jobs{state=\"cancelled\"} 5\n"));
  EXPECT_TRUE(Contains(text, "# TYPE lodge_segments_queued gauge\nlodge_segments_queued 7\n"));
  EXPECT_TRUE(Contains(text, "lodge_segments_running 2\n"));
  EXPECT_TRUE(Contains(text, "lodge_segments_done 11\n"));
  EXPECT_TRUE(Contains(text, "lodge_worker_segments_done{worker=\"node\\\"1\\\\\\n\"} 9\n"));
  EXPECT_TRUE(
      Contains(text, "lodge_worker_heartbeat_age_seconds{worker=\"node\\\"1\\\\\\n\"} 0.25\n"));
  EXPECT_TRUE(Contains(text, "lodge_store_bytes 0\n"));
  EXPECT_TRUE(Contains(text, "lodge_segment_latency_seconds_count 0\n"));
}

TEST(MetricsHookTest, TimesDispatchToResultOnce) {
  testing::FakeClock clock;
  CoordinatorMetrics m(":memory:");
  MetricsHook hook(&m, &clock);
  v1::SegmentTask task;
  task.set_job_id("j1");
  task.set_window_index(3);
  task.set_attempt(1);
  hook.OnDispatch(task);
  clock.Advance(std::chrono::milliseconds(2500));
  v1::SegmentResult result;
  result.set_job_id("j1");
  result.set_window_index(3);
  result.set_attempt(1);
  hook.OnResult(result);
  hook.OnResult(result);  // a duplicate is not timed twice
  std::string text = m.Render();
  EXPECT_TRUE(Contains(text, "lodge_segment_latency_seconds_bucket{le=\"2.5\"} 1\n")) << text;
  EXPECT_TRUE(Contains(text, "lodge_segment_latency_seconds_sum 2.5\n"));
  EXPECT_TRUE(Contains(text, "lodge_segment_latency_seconds_count 1\n"));
}

// A loopback TCP client with poll() deadlines.
class Conn {
 public:
  explicit Conn(const std::string& endpoint) {
    const size_t colon = endpoint.rfind(':');
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<uint16_t>(std::stoi(endpoint.substr(colon + 1))));
    ::inet_pton(AF_INET, endpoint.substr(0, colon).c_str(), &a.sin_addr);
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    ok_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Conn() { ::close(fd_); }
  bool ok() const { return ok_; }
  void Send(const std::string& s) { (void)!::send(fd_, s.data(), s.size(), MSG_NOSIGNAL); }
  // Everything until the server closes (or the timeout).
  std::string ReadAll() {
    std::string out;
    char buf[4096];
    while (true) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, kIoTimeoutMs) <= 0) return out + "<timeout>";
      const ssize_t r = ::recv(fd_, buf, sizeof buf, 0);
      if (r <= 0) return out;
      out.append(buf, static_cast<size_t>(r));
    }
  }

 private:
  int fd_ = -1;
  bool ok_ = false;
};

std::string Get(const std::string& endpoint, const std::string& request) {
  Conn c(endpoint);
  if (!c.ok()) return "<connect failed>";
  c.Send(request);
  return c.ReadAll();
}

TEST(MetricsServerTest, ServesRoutesAndRejectsBadRequests) {
  MetricsServer server("127.0.0.1:0", [] { return std::string("lodge_x 1\n"); });
  ASSERT_TRUE(server.Start().ok());
  const std::string ep = server.endpoint();
  ASSERT_NE(ep, "127.0.0.1:0");
  std::string r = Get(ep, "GET /metrics HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(r.substr(0, 15), "HTTP/1.1 200 OK") << r;
  EXPECT_TRUE(Contains(r, "Content-Type: text/plain; version=0.0.4"));
  EXPECT_EQ(r.substr(r.size() - 10), "lodge_x 1\n");
  EXPECT_EQ(Get(ep, "GET /healthz HTTP/1.0\r\n\r\n").substr(0, 15), "HTTP/1.1 200 OK");
  EXPECT_EQ(Get(ep, "GET /nope HTTP/1.1\r\n\r\n").substr(0, 12), "HTTP/1.1 404");
  EXPECT_EQ(Get(ep, "POST /metrics HTTP/1.1\r\n\r\n").substr(0, 12), "HTTP/1.1 405");
  EXPECT_EQ(Get(ep, "garbage\r\n\r\n").substr(0, 12), "HTTP/1.1 400");
  std::string huge =
      "GET /metrics HTTP/1.1\r\nX: " + std::string(MetricsServer::kMaxRequestBytes + 10, 'a');
  EXPECT_EQ(Get(ep, huge).substr(0, 12), "HTTP/1.1 431");
}

TEST(MetricsServerTest, SlowClientsDoNotBlockOthersOrStop) {
  MetricsServer server("127.0.0.1:0", [] { return std::string("lodge_x 1\n"); });
  ASSERT_TRUE(server.Start().ok());
  Conn silent(server.endpoint());  // connects, never sends
  Conn half(server.endpoint());    // sends half a request
  ASSERT_TRUE(silent.ok() && half.ok());
  half.Send("GET /metr");
  const std::string r = Get(server.endpoint(), "GET /metrics HTTP/1.1\r\n\r\n");
  EXPECT_EQ(r.substr(0, 15), "HTTP/1.1 200 OK") << r;
  server.Stop();  // returns with the two connections open (the test would hang otherwise)
}

TEST(MetricsServerTest, DropsAClientSilentPastItsTimeout) {
  MetricsServer server(
      "127.0.0.1:0", [] { return std::string("lodge_x 1\n"); }, std::chrono::milliseconds(50));
  ASSERT_TRUE(server.Start().ok());
  Conn silent(server.endpoint());
  ASSERT_TRUE(silent.ok());
  EXPECT_EQ(silent.ReadAll(), "");  // closed by the server, not "<timeout>" (kIoTimeoutMs)
}

TEST(MetricsServerTest, BadBindAddressNamesTheFlag) {
  MetricsServer a("no-port", [] { return std::string(); });
  Status st = a.Start();
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_TRUE(Contains(st.ToString(), "--metrics-bind no-port")) << st.ToString();
  MetricsServer b("127.0.0.1:x1", [] { return std::string(); });
  EXPECT_TRUE(Contains(b.Start().ToString(), "bad port"));
}

}  // namespace
}  // namespace lodge::coordinator
