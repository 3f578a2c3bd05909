// CoordinatorMetrics: what the coordinator's `/metrics` endpoint serves (coordinator/
// metrics_server.h), in the Prometheus text exposition format 0.0.4
// (https://prometheus.io/docs/instrumenting/exposition_formats/).
//
// Series (all prefixed `lodge_`):
//   jobs{state="queued|running|succeeded|failed|cancelled"}   gauge, jobs the scheduler holds
//   segments_queued / segments_running / segments_done         gauges, local windows (segments)
//                                        of the held jobs: waiting for a worker / out / finished
//   workers                                                    gauge, registered workers
//   worker_segments_done{worker}, worker_segments_running{worker}, worker_capacity{worker},
//   worker_heartbeat_age_seconds{worker}                       gauges, per registered worker
//   segment_latency_seconds                                    histogram, dispatch -> result
//   global_stage_seconds                                       histogram, JobBackend::Plan time
//   store_bytes                                                gauge, SQLite file (+ -wal) size
//   metrics_snapshot_age_seconds                               gauge, age of the served snapshot
// `segments_queued` is what an autoscaler scales workers on (deploy/k8s/worker-hpa.yaml).
//
// Why hand-written: Debian 12 ships no prometheus-cpp (`apt-cache policy libprometheus-cpp-dev`:
// no candidate), and the format is a few lines of text per series.
//
// Flow: the coordinator's server thread owns a MetricsHook (not thread-safe): it times each
// dispatched segment until its result and, at most every kPublishInterval, copies the
// scheduler's and registry's counts into a MetricsSnapshot that it hands to CoordinatorMetrics
// (one short mutex hold). The pool threads report global-stage times; the HTTP thread renders
// the last snapshot. Nothing the HTTP side does can block the server thread for longer than a
// copy of the snapshot.
//
// Thread safety: CoordinatorMetrics is thread-safe; MetricsHook belongs to one thread.
#ifndef LODGE_COORDINATOR_METRICS_H_
#define LODGE_COORDINATOR_METRICS_H_

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>
#include <vector>

#include "common/transport/clock.h"
#include "coordinator/worker_registry.h"
#include "lodge/v1/segment.pb.h"

namespace lodge::coordinator {

class Scheduler;

// Job states in the order of StoredJobState (1..5), as the `state` label spells them.
inline constexpr std::array<const char*, 5> kJobStateLabels = {"queued", "running", "succeeded",
                                                               "failed", "cancelled"};
// At most this many per-worker series are exported (a bound on the reply's size).
inline constexpr size_t kMaxWorkerSeries = 4096;
// Worker names (from READY, untrusted) are cut to this many bytes in labels.
inline constexpr size_t kMaxLabelBytes = 128;

struct WorkerSample {
  std::string name;
  int capacity = 0;
  int busy = 0;
  int64_t segments_done = 0;
  double heartbeat_age_seconds = 0;
};

struct MetricsSnapshot {
  std::array<int64_t, 5> jobs{};  // by kJobStateLabels
  int64_t segments_queued = 0, segments_running = 0, segments_done = 0;
  std::vector<WorkerSample> workers;
  std::chrono::steady_clock::time_point taken{};
};

// A cumulative histogram with fixed upper bounds (plus +Inf).
class Histogram {
 public:
  explicit Histogram(std::vector<double> upper_bounds);
  void Observe(double value);
  // Appends `name_bucket{le=..}`, `name_sum`, `name_count` lines.
  void Render(const std::string& name, const std::string& help, std::string* out) const;

 private:
  std::vector<double> bounds_;
  std::vector<uint64_t> counts_;  // per bucket, non-cumulative; last = +Inf
  double sum_ = 0;
  uint64_t count_ = 0;
};

class CoordinatorMetrics {
 public:
  // `store_path` is the SQLite file whose size is reported (":memory:" reports 0).
  explicit CoordinatorMetrics(std::string store_path);

  void Publish(MetricsSnapshot snapshot);
  void ObserveSegmentLatency(double seconds);
  void ObserveGlobalStage(double seconds);
  // The whole exposition (text format 0.0.4), from the last published snapshot.
  std::string Render() const;

 private:
  const std::string store_path_;
  mutable std::mutex mu_;
  MetricsSnapshot snapshot_;   // guarded by mu_
  Histogram segment_latency_;  // guarded by mu_
  Histogram global_stage_;     // guarded by mu_
};

// The server thread's side: segment timing and periodic snapshots.
class MetricsHook {
 public:
  // At most one snapshot per this interval (jobs are counted by walking the scheduler's jobs).
  static constexpr std::chrono::milliseconds kPublishInterval{250};
  // Dispatch times kept at most (older entries are dropped; a lost segment's entry goes when
  // its retry is dispatched or this bound is hit).
  static constexpr size_t kMaxInFlight = 1 << 16;

  MetricsHook(CoordinatorMetrics* metrics, const transport::Clock* clock)
      : metrics_(metrics), clock_(clock) {}

  void OnDispatch(const v1::SegmentTask& task);
  void OnResult(const v1::SegmentResult& result);
  // Publishes a snapshot if kPublishInterval has passed since the last one (or `force`).
  void MaybePublish(const Scheduler& scheduler, const WorkerRegistry& registry, bool force);
  CoordinatorMetrics* metrics() const { return metrics_; }

 private:
  using Key = std::tuple<std::string, int, int>;  // job, window, attempt
  CoordinatorMetrics* metrics_;
  const transport::Clock* clock_;
  std::map<Key, transport::Clock::TimePoint> dispatched_;
  transport::Clock::TimePoint last_publish_{};
  bool published_ = false;
};

// Prometheus label value escaping (\ " and newline), cut to kMaxLabelBytes.
std::string EscapeLabelValue(const std::string& value);

}  // namespace lodge::coordinator

#endif  // LODGE_COORDINATOR_METRICS_H_
