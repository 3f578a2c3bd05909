#include "coordinator/metrics.h"

#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <utility>

#include "coordinator/scheduler.h"

namespace lodge::coordinator {
namespace {

// Segment latency buckets: a tiny test window takes ~0.1 s, a full-size one on a slow CPU up
// to the default 30 min deadline (scheduler.h).
const std::vector<double> kSegmentLatencyBounds = {0.05, 0.1, 0.25, 0.5, 1,   2.5, 5,
                                                   10,   30,  60,   120, 300, 600, 1800};
// Global stage: one song's 1024-frame windows, seconds to many minutes.
const std::vector<double> kGlobalStageBounds = {0.1, 0.5, 1,   2.5, 5,   10,
                                                30,  60,  120, 300, 600, 1800};

// A number as Prometheus reads it (NaN/Inf spelled its way, integers without a fraction).
std::string Num(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void Header(std::string* out, const char* name, const char* type, const char* help) {
  *out += "# HELP lodge_";
  *out += name;
  *out += ' ';
  *out += help;
  *out += "\n# TYPE lodge_";
  *out += name;
  *out += ' ';
  *out += type;
  *out += '\n';
}

void Sample(std::string* out, const std::string& name, const std::string& labels, double v) {
  *out += "lodge_" + name;
  if (!labels.empty()) *out += "{" + labels + "}";
  *out += ' ' + Num(v) + '\n';
}

void Gauge(std::string* out, const char* name, const char* help, double v) {
  Header(out, name, "gauge", help);
  Sample(out, name, "", v);
}

int64_t FileBytes(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 ? static_cast<int64_t>(st.st_size) : 0;
}

}  // namespace

std::string EscapeLabelValue(const std::string& value) {
  std::string out;
  for (char c : value.substr(0, kMaxLabelBytes)) {
    if (c == '\\')
      out += "\\\\";
    else if (c == '"')
      out += "\\\"";
    else if (c == '\n')
      out += "\\n";
    else
      out += c;
  }
  return out;
}

Histogram::Histogram(std::vector<double> upper_bounds)
    : bounds_(std::move(upper_bounds)), counts_(bounds_.size() + 1, 0) {}

void Histogram::Observe(double value) {
  if (std::isnan(value)) return;
  const size_t i = static_cast<size_t>(std::lower_bound(bounds_.begin(), bounds_.end(), value) -
                                       bounds_.begin());
  ++counts_[i];
  sum_ += value;
  ++count_;
}

void Histogram::Render(const std::string& name, const std::string& help, std::string* out) const {
  *out += "# HELP lodge_" + name + " " + help + "\n# TYPE lodge_" + name + " histogram\n";
  uint64_t cumulative = 0;
  for (size_t i = 0; i < counts_.size(); ++i) {
    cumulative += counts_[i];
    const std::string le = i < bounds_.size() ? Num(bounds_[i]) : "+Inf";
    Sample(out, name + "_bucket", "le=\"" + le + "\"", static_cast<double>(cumulative));
  }
  Sample(out, name + "_sum", "", sum_);
  Sample(out, name + "_count", "", static_cast<double>(count_));
}

CoordinatorMetrics::CoordinatorMetrics(std::string store_path)
    : store_path_(std::move(store_path)),
      segment_latency_(kSegmentLatencyBounds),
      global_stage_(kGlobalStageBounds) {}

void CoordinatorMetrics::Publish(MetricsSnapshot snapshot) {
  std::lock_guard<std::mutex> lock(mu_);
  snapshot_ = std::move(snapshot);
}

void CoordinatorMetrics::ObserveSegmentLatency(double seconds) {
  std::lock_guard<std::mutex> lock(mu_);
  segment_latency_.Observe(seconds);
}

void CoordinatorMetrics::ObserveGlobalStage(double seconds) {
  std::lock_guard<std::mutex> lock(mu_);
  global_stage_.Observe(seconds);
}

std::string CoordinatorMetrics::Render() const {
  MetricsSnapshot s;
  std::string out;
  {
    std::lock_guard<std::mutex> lock(mu_);
    s = snapshot_;
    segment_latency_.Render("segment_latency_seconds",
                            "Seconds from a segment's dispatch to its accepted result.", &out);
    global_stage_.Render("global_stage_seconds", "Seconds of one song's global stage.", &out);
  }
  Header(&out, "jobs", "gauge", "Jobs held by the coordinator, by state.");
  for (size_t i = 0; i < kJobStateLabels.size(); ++i) {
    Sample(&out, "jobs", std::string("state=\"") + kJobStateLabels[i] + "\"",
           static_cast<double>(s.jobs[i]));
  }
  Gauge(&out, "segments_queued", "Segments (local windows) waiting for a worker.",
        static_cast<double>(s.segments_queued));
  Gauge(&out, "segments_running", "Segments out on workers.",
        static_cast<double>(s.segments_running));
  Gauge(&out, "segments_done", "Segments finished, over the jobs held.",
        static_cast<double>(s.segments_done));
  Gauge(&out, "workers", "Registered workers.", static_cast<double>(s.workers.size()));
  struct PerWorker {
    const char* name;
    const char* help;
    double (*value)(const WorkerSample&);
  };
  const PerWorker per_worker[] = {
      {"worker_segments_done", "Segments a worker finished since it registered.",
       [](const WorkerSample& w) { return static_cast<double>(w.segments_done); }},
      {"worker_segments_running", "Segments out on a worker.",
       [](const WorkerSample& w) { return static_cast<double>(w.busy); }},
      {"worker_capacity", "Segments a worker computes at once.",
       [](const WorkerSample& w) { return static_cast<double>(w.capacity); }},
      {"worker_heartbeat_age_seconds", "Seconds since the last message from a worker.",
       [](const WorkerSample& w) { return w.heartbeat_age_seconds; }},
  };
  for (const PerWorker& m : per_worker) {
    Header(&out, m.name, "gauge", m.help);
    for (const WorkerSample& w : s.workers) {
      Sample(&out, m.name, "worker=\"" + EscapeLabelValue(w.name) + "\"", m.value(w));
    }
  }
  const bool memory = store_path_.empty() || store_path_ == ":memory:";
  Gauge(
      &out, "store_bytes", "Bytes of the SQLite job store (file + write-ahead log).",
      memory ? 0.0 : static_cast<double>(FileBytes(store_path_) + FileBytes(store_path_ + "-wal")));
  const double age =
      s.taken == std::chrono::steady_clock::time_point{}
          ? -1.0
          : std::chrono::duration<double>(std::chrono::steady_clock::now() - s.taken).count();
  Gauge(&out, "metrics_snapshot_age_seconds",
        "Age of the counts served (-1 before the first snapshot).", age);
  return out;
}

void MetricsHook::OnDispatch(const v1::SegmentTask& task) {
  if (dispatched_.size() >= kMaxInFlight) dispatched_.erase(dispatched_.begin());
  dispatched_[{task.job_id(), task.window_index(), task.attempt()}] = clock_->Now();
}

void MetricsHook::OnResult(const v1::SegmentResult& result) {
  auto it = dispatched_.find({result.job_id(), result.window_index(), result.attempt()});
  if (it == dispatched_.end()) return;
  const bool ok = result.error().code() == 0;
  if (ok)
    metrics_->ObserveSegmentLatency(
        std::chrono::duration<double>(clock_->Now() - it->second).count());
  // Earlier attempts of the same window will never be timed once one result is in.
  auto first = dispatched_.lower_bound({result.job_id(), result.window_index(), 0});
  auto last = ok ? dispatched_.upper_bound({result.job_id(), result.window_index(), INT32_MAX})
                 : std::next(it);
  dispatched_.erase(ok ? first : it, last);
}

void MetricsHook::MaybePublish(const Scheduler& scheduler, const WorkerRegistry& registry,
                               bool force) {
  const auto now = clock_->Now();
  if (published_ && !force && now - last_publish_ < kPublishInterval) return;
  published_ = true;
  last_publish_ = now;
  MetricsSnapshot s;
  const SchedulerCounts c = scheduler.Counts();
  s.jobs = c.jobs;
  s.segments_queued = c.windows_pending;
  s.segments_running = c.windows_running;
  s.segments_done = c.windows_done;
  std::set<std::string> names;  // READY names need not be unique; series must be
  for (const auto& [id, w] : registry.workers()) {
    if (s.workers.size() >= kMaxWorkerSeries) break;
    std::string name = w.name.substr(0, kMaxLabelBytes);
    for (int n = 2; !names.insert(name).second; ++n)
      name = w.name.substr(0, kMaxLabelBytes) + "#" + std::to_string(n);
    s.workers.push_back({name, w.capacity, w.busy, w.segments_done,
                         std::chrono::duration<double>(now - w.last_seen).count()});
  }
  s.taken = std::chrono::steady_clock::now();
  metrics_->Publish(std::move(s));
}

}  // namespace lodge::coordinator
