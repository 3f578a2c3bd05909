#include "coordinator/coordinator_main.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <mutex>

#include "common/base/duration.h"
#include "common/base/logging.h"
#include "common/flags/flags.h"
#include "common/transport/signal_waiter.h"
#include "coordinator/coordinator.h"
#include "coordinator/metrics.h"
#include "coordinator/metrics_server.h"

namespace lodge::coordinator {

Status ParseKeepFinished(const std::string& text, SchedulerOptions* options) {
  if (!text.empty() &&
      std::all_of(text.begin(), text.end(), [](unsigned char c) { return std::isdigit(c) != 0; })) {
    constexpr size_t kMaxCountDigits = 9;  // fits an int
    if (text.size() > kMaxCountDigits) {
      return InvalidArgumentError("--keep-finished " + text + ": a count must be under 1e9");
    }
    options->keep_finished_count = std::stoi(text);
    return OkStatus();
  }
  auto d = ParseDuration(text, "--keep-finished");
  if (!d.ok()) {
    return InvalidArgumentError(d.status().message() + " (or a count of jobs such as 1000)");
  }
  options->keep_finished_for = *d;
  return OkStatus();
}

int CoordinatorMain(int argc, char** argv, const BackendFactory& make_backend) {
  CoordinatorOptions opt;
  CLI::App app{"lodge-coordinator: runs the global stage, dispatches segments to workers, stitches",
               "lodge-coordinator"};
  std::string model, curve_key, allow_workers, allow_clients, log_level = "info";
  // Every time is a DURATION held as milliseconds (common/flags/flags.h); the old "-ms"/"-s"
  // spellings set the same variables, with a deprecation warning.
  constexpr std::chrono::milliseconds kMs{1}, kS{1000};
  int64_t heartbeat_ms = opt.heartbeat_interval.count();
  int64_t deadline_ms = opt.scheduler.segment_deadline.count();
  int64_t numerics_wait_ms = opt.scheduler.numerics_wait.count();
  double max_message_mb = static_cast<double>(opt.max_message_bytes) / (1 << 20);
  app.add_option("--model", model, "model bundle (.safetensors from `lodge convert`)")
      ->required()
      ->envname("LODGE_MODEL");
  app.add_option("--workers-bind", opt.worker_endpoint, "endpoint workers connect to")
      ->capture_default_str();
  app.add_option("--clients-bind", opt.client_endpoint, "endpoint `lodge` connects to")
      ->capture_default_str();
  app.add_option("--store", opt.store_path, "SQLite job store")->capture_default_str();
  app.add_option("--output-dir", opt.scheduler.output_dir, "where stitched outputs are written")
      ->capture_default_str();
  flags::AddDaemonDuration(&app, "--heartbeat", "heartbeat interval (500ms, 2s, ...)",
                           &heartbeat_ms, "--heartbeat-ms", kMs);
  app.add_option("--liveness", opt.liveness, "missed heartbeats before a worker is evicted")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  flags::AddDaemonDuration(&app, "--segment-deadline",
                           "how long a segment may take before it is retried (10m, 1h, ...)",
                           &deadline_ms, "--segment-deadline-s", kS);
  app.add_option("--max-attempts", opt.scheduler.max_attempts, "failed attempts before a job fails")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--background-threads,--planner-threads", opt.background_threads,
                 "songs in the global stage or jobs writing their outputs at once")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--max-message-mb", max_message_mb,
                 "largest message sent or accepted (workers and clients: the same)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--curve-key", curve_key, "CURVE: the coordinator's key pair file (lodge keygen)");
  app.add_option("--allow-workers", allow_workers, "CURVE: file of worker public keys let in");
  app.add_option("--allow-clients", allow_clients, "CURVE: file of client public keys let in");
  std::string metrics_bind;
  app.add_option("--metrics-bind", metrics_bind,
                 "serve Prometheus /metrics (and /healthz) on HOST:PORT (port 0: any free port)");
  app.add_option("--log-level", log_level, "log verbosity")
      ->envname("LODGE_LOG_LEVEL")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->capture_default_str();
  // Numerics (coordinator/numerics_pin.h): one worker fingerprint per job unless allowed.
  app.add_flag("--allow-mixed-numerics", opt.scheduler.allow_mixed_numerics,
               "let one job's windows run on workers with different numerics fingerprints "
               "(their outputs may then differ in the last bits from a one-worker run)");
  flags::AddDaemonDuration(&app, "--numerics-wait",
                           "how long a job waits for a worker with its numerics before its status "
                           "says so (30s, 2m, ...)",
                           &numerics_wait_ms, "--numerics-wait-s", kS);
  // Retention (retention.cc): "7d" (a duration, common/base/duration.h) or "100" (a count).
  std::string keep_finished;
  app.add_option("--keep-finished", keep_finished,
                 "delete ended jobs (store rows and outputs) once they ended this long ago "
                 "(e.g. 7d, 12h) or beyond this many most recent (e.g. 1000); default: keep all")
      ->type_name("DURATION|N");
  // Where the global stage runs (proto/README.md §5.7).
  std::string global_stage = "coordinator";
  app.add_option(
         "--global-stage", global_stage,
         "where global windows are sampled: coordinator (its background threads) or "
         "workers (as tasks, to workers that offer them; the coordinator only plans and stitches)")
      ->capture_default_str()
      ->check(CLI::IsMember({"coordinator", "workers"}));
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return flags::ExitForParseError(app, e);  // "lodge-coordinator: <what>", exit 2
  }
  InitLogging(ParseLogLevel(log_level));
  auto log = GetLogger("coordinator");
  // Block SIGTERM/SIGINT before any thread exists (model loading may start some), so only the
  // waiter sees them; what to stop is armed once it exists.
  transport::StopOnSignal signals([&](int sig) { log->info("signal {}: shutting down", sig); });
  // "lodge-coordinator: <what>: <cause>", as `lodge` prints its errors: the status code name
  // stays in the log (--log-level debug).
  auto fail = [&](const Status& st) {
    log->debug("lodge-coordinator: {}", st.ToString());
    std::fprintf(stderr, "lodge-coordinator: %s\n", st.message().c_str());
    return st.code() == StatusCode::kInvalidArgument ? 2 : 1;
  };
  if (!keep_finished.empty()) {
    Status kept = ParseKeepFinished(keep_finished, &opt.scheduler);
    if (!kept.ok()) return fail(kept);
  }
  opt.scheduler.global_on_workers = global_stage == "workers";
  opt.heartbeat_interval = std::chrono::milliseconds(heartbeat_ms);
  opt.scheduler.numerics_wait = std::chrono::milliseconds(numerics_wait_ms);
  opt.scheduler.segment_deadline = std::chrono::milliseconds(deadline_ms);
  opt.max_message_bytes = static_cast<size_t>(max_message_mb * (1 << 20));
  // Absolute, so JobInfo.output_path names the file wherever the client runs.
  {
    std::error_code ec;
    const std::filesystem::path abs = std::filesystem::absolute(opt.scheduler.output_dir, ec);
    if (!ec) opt.scheduler.output_dir = abs.lexically_normal().string();
  }
  if (!curve_key.empty()) {
    auto keys = transport::ReadCurveKeyFile(curve_key);
    if (!keys.ok()) return fail(keys.status());
    opt.curve_keys = *keys;
    if (allow_workers.empty() || allow_clients.empty()) {
      return fail(InvalidArgumentError("--curve-key needs --allow-workers and --allow-clients"));
    }
    auto w = transport::ReadCurveAllowList(allow_workers);
    if (!w.ok()) return fail(w.status());
    auto c = transport::ReadCurveAllowList(allow_clients);
    if (!c.ok()) return fail(c.status());
    opt.allowed_workers = *w;
    opt.allowed_clients = *c;
  } else if (!allow_workers.empty() || !allow_clients.empty()) {
    return fail(InvalidArgumentError("--allow-workers/--allow-clients need --curve-key"));
  }
  // Before the model loads, so a bad --metrics-bind fails at once.
  CoordinatorMetrics metrics(opt.store_path);
  std::unique_ptr<MetricsServer> metrics_server;
  if (!metrics_bind.empty()) {
    opt.metrics = &metrics;
    metrics_server =
        std::make_unique<MetricsServer>(metrics_bind, [&] { return metrics.Render(); });
    if (Status m = metrics_server->Start(); !m.ok()) return fail(m);
  }
  auto backend = make_backend(model);
  if (!backend.ok()) return fail(backend.status().WithContext("--model " + model));

  transport::SystemClock clock;
  zmq::context_t context;
  Coordinator coordinator(context, backend->get(), &clock, opt);
  const Status st = signals.RunUntilStopped(coordinator, [&] {
    std::printf("LISTENING workers=%s clients=%s\n", coordinator.worker_endpoint().c_str(),
                coordinator.client_endpoint().c_str());
    if (metrics_server) {
      std::printf("METRICS http://%s/metrics\n", metrics_server->endpoint().c_str());
    }
    std::fflush(stdout);
  });
  return st.ok() ? 0 : fail(st);
}

}  // namespace lodge::coordinator
