// Load (labels heavy, load; issue 11): 200 jobs from 4 clients against the product
// lodge-coordinator and 2 lodge-workers with a tiny random bundle (`lodge convert --random
// --preset tiny`), while a fifth client measures `status` round trips. Every job must end
// SUCCEEDED, none lost or duplicated. The figures -- p50/p99 status latency, peak coordinator
// RSS, store bytes per job -- are printed (and recorded as test properties), not asserted:
// timings belong to measurements, not to pass/fail. Run: ctest --test-dir build -L load.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "common/base/file_util.h"
#include "common/pipeline/generate.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/client.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/cluster/process_cluster.h"
#include "tests/util/test_util.h"

namespace lodge::testing {
namespace {

constexpr int kClients = 4;
constexpr int kJobsPerClient = 50;
constexpr int kFrames = 300;  // two local windows
constexpr int kSteps = 2;

long PeakRssKiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

class LoadTest : public ProcessClusterTest {};

TEST_F(LoadTest, TwoHundredJobsFromFourClientsAllFinish) {
  const std::string bundle = dir_ + "/tiny.safetensors";
  auto [rc, out] = Lodge({"convert", "--random", "--preset", "tiny", "-o", bundle});
  ASSERT_EQ(rc, 0) << out;
  Subprocess c({LODGE_COORDINATOR_BIN, "--model", bundle, "--workers-bind", "tcp://127.0.0.1:*",
                "--clients-bind", "tcp://127.0.0.1:*", "--store", store_, "--output-dir",
                dir_ + "/out", "--heartbeat", "1s", "--log-level", "warn"},
               dir_ + "/coordinator.log");
  auto line = c.ReadLineStartingWith("LISTENING ", 30000);
  ASSERT_TRUE(line.has_value());
  Endpoints ep;
  const auto w = line->find("workers="), cl = line->find(" clients=");
  ep.workers = line->substr(w + 8, cl - w - 8);
  ep.clients = line->substr(cl + 9);
  std::vector<std::unique_ptr<Subprocess>> workers;
  for (int i = 0; i < 2; ++i) {
    workers.push_back(std::make_unique<Subprocess>(
        std::vector<std::string>{LODGE_WORKER_BIN, "--connect", ep.workers, "--model", bundle,
                                 "--name", Numbered("w", i), "--log-level", "warn"},
        dir_ + "/worker" + std::to_string(i) + ".log"));
  }
  diffusion::SamplerOptions sampler = pipeline::DefaultLocalSamplerOptions();
  sampler.steps = kSteps;
  std::mutex mu;
  std::vector<std::string> ids;
  std::atomic<int> submit_errors{0};
  std::atomic<bool> submitting_done{false};
  auto client_for = [&](zmq::context_t& ctx) {
    transport::ClientOptions opt;
    opt.endpoint = ep.clients;
    opt.timeout_ms = 30000;
    return transport::CoordinatorClient::Connect(ctx, opt);
  };
  std::vector<std::thread> submitters;
  for (int k = 0; k < kClients; ++k) {
    submitters.emplace_back([&, k] {
      zmq::context_t ctx;
      auto client = client_for(ctx);
      if (!client.ok()) {
        submit_errors += kJobsPerClient;
        return;
      }
      for (int j = 0; j < kJobsPerClient; ++j) {
        v1::ClientRequest req;
        v1::JobSpec* spec = req.mutable_submit()->mutable_spec();
        spec->set_song("load_" + std::to_string(k) + "_" + std::to_string(j));
        const auto npy = FakeFeaturesNpy(kFrames, static_cast<uint32_t>(k * 1000 + j));
        spec->set_features_npy(std::string(npy.begin(), npy.end()));
        spec->set_seed(static_cast<uint64_t>(j));
        spec->set_global_steps(kSteps);
        transport::SamplerOptionsToProto(sampler, spec->mutable_sampler());
        auto reply = (*client)->Call(req);
        if (!reply.ok()) {
          ++submit_errors;
          continue;
        }
        std::lock_guard<std::mutex> lock(mu);
        ids.push_back(reply->submit().job_id());
      }
    });
  }
  // The fifth client: status round trips while the others submit and the jobs run.
  std::vector<double> latency_ms;
  std::thread prober([&] {
    zmq::context_t ctx;
    auto client = client_for(ctx);
    if (!client.ok()) return;
    for (;;) {
      v1::ClientRequest req;
      req.mutable_list();
      const auto t0 = std::chrono::steady_clock::now();
      auto reply = (*client)->Call(req);
      latency_ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (!reply.ok()) continue;
      int ended = 0;
      for (const auto& j : reply->list().jobs()) ended += j.state() >= v1::JOB_SUCCEEDED ? 1 : 0;
      if (submitting_done && ended == reply->list().jobs_size()) break;
      if (latency_ms.size() > 200000) break;  // bounded
    }
  });
  for (auto& t : submitters) t.join();
  submitting_done = true;
  prober.join();
  EXPECT_EQ(submit_errors.load(), 0);
  ASSERT_EQ(ids.size(), static_cast<size_t>(kClients * kJobsPerClient));
  EXPECT_EQ(std::set<std::string>(ids.begin(), ids.end()).size(), ids.size())
      << "duplicate job ids";
  v1::ClientRequest list;
  list.mutable_list();
  auto reply = Call(ep, list, 30000);
  ASSERT_TRUE(reply.ok()) << reply.status().ToString();
  EXPECT_EQ(reply->list().jobs_size(), kClients * kJobsPerClient) << "a job was lost or duplicated";
  int succeeded = 0;
  for (const auto& j : reply->list().jobs()) succeeded += j.state() == v1::JOB_SUCCEEDED ? 1 : 0;
  EXPECT_EQ(succeeded, kClients * kJobsPerClient);
  const long rss = PeakRssKiB(c.pid());
  std::sort(latency_ms.begin(), latency_ms.end());
  const double p50 = latency_ms.empty() ? -1 : latency_ms[latency_ms.size() / 2];
  const double p99 = latency_ms.empty() ? -1 : latency_ms[latency_ms.size() * 99 / 100];
  c.Signal(SIGTERM);
  EXPECT_EQ(c.Wait(30000), 0);
  uintmax_t store_bytes = 0;
  for (const char* suffix : {"", "-wal"}) {
    std::error_code ec;
    const auto n = std::filesystem::file_size(store_ + suffix, ec);
    if (!ec) store_bytes += n;
  }
  std::printf(
      "LOAD jobs=%d status_requests=%zu p50_ms=%.2f p99_ms=%.2f coordinator_peak_rss_mib=%.1f "
      "store_bytes_per_job=%ju\n",
      kClients * kJobsPerClient, latency_ms.size(), p50, p99, rss / 1024.0,
      store_bytes / static_cast<uintmax_t>(kClients * kJobsPerClient));
  RecordProperty("status_p50_ms", std::to_string(p50));
  RecordProperty("status_p99_ms", std::to_string(p99));
  RecordProperty("coordinator_peak_rss_kib", std::to_string(rss));
  for (auto& p : workers) {
    p->Signal(SIGTERM);
    EXPECT_EQ(p->Wait(30000), 0);
  }
}

}  // namespace
}  // namespace lodge::testing
