#include "worker/worker_main.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <mutex>

#include "common/base/logging.h"
#include "common/base/utf8.h"
#include "common/flags/flags.h"
#include "common/transport/signal_waiter.h"
#include "worker/worker.h"

namespace lodge::worker {

int WorkerMain(int argc, char** argv, const ExecutorFactory& make_executor) {
  return WorkerMain(argc, argv,
                    PrecisionExecutorFactory([&](const std::string& model, nn::ops::Precision) {
                      return make_executor(model);
                    }));
}

int WorkerMain(int argc, char** argv, const PrecisionExecutorFactory& make_executor) {
  WorkerOptions opt;
  CLI::App app{"lodge-worker: samples LODGE segments for a coordinator", "lodge-worker"};
  std::string model, server_key, key, log_level = "info", precision = "fp32";
  // Every time is a DURATION held as milliseconds (common/flags/flags.h); the old "-ms"
  // spellings set the same variables, with a deprecation warning.
  constexpr std::chrono::milliseconds kMs{1};
  int64_t heartbeat_ms = opt.heartbeat_interval.count();
  int64_t reconnect_ms = opt.reconnect_initial.count();
  int64_t reconnect_max_ms = opt.reconnect_max.count();
  double max_message_mb = static_cast<double>(opt.max_message_bytes) / (1 << 20);
  app.add_option("--connect", opt.coordinator_endpoint, "coordinator worker endpoint")
      ->required()
      ->envname("LODGE_COORDINATOR_WORKERS");
  app.add_option("--model", model,
                 "model bundle (.safetensors); its hash must match the coordinator's")
      ->required()
      ->envname("LODGE_MODEL");
  app.add_option("--threads", opt.threads,
                 "threads inside one segment (its GEMMs and attention heads; same output for any)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--precision", precision, "GEMM precision of the networks: fp32|bf16")
      ->capture_default_str();
  app.add_option("--capacity", opt.capacity, "segments computed at once")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  flags::AddDaemonDuration(&app, "--heartbeat", "heartbeat interval (500ms, 2s, ...)",
                           &heartbeat_ms, "--heartbeat-ms", kMs);
  app.add_option("--liveness", opt.liveness, "missed heartbeats before reconnecting")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  flags::AddDaemonDuration(
      &app, "--reconnect",
      "first reconnect delay; it doubles up to --reconnect-max (500ms, 1s, ...)", &reconnect_ms,
      "--reconnect-ms", kMs);
  flags::AddDaemonDuration(&app, "--reconnect-max", "largest reconnect delay (30s, 1m, ...)",
                           &reconnect_max_ms, "--reconnect-max-ms", kMs);
  app.add_option("--name", opt.name, "name shown by `lodge workers` (default host:pid)");
  bool no_global_tasks = false;
  app.add_flag("--no-global-tasks", no_global_tasks,
               "do not offer to run global windows (lodge-coordinator --global-stage workers)");
  app.add_option("--max-message-mb", max_message_mb,
                 "largest message sent or accepted (as the coordinator's)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  app.add_option("--server-key", server_key, "CURVE: the coordinator's public key file (.pub)");
  app.add_option("--key", key, "CURVE: this worker's key pair file (lodge keygen)");
  app.add_option("--log-level", log_level, "log verbosity")
      ->envname("LODGE_LOG_LEVEL")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error", "off"}))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return flags::ExitForParseError(app, e);  // "lodge-worker: <what>", exit 2
  }
  InitLogging(ParseLogLevel(log_level));
  // Block SIGTERM/SIGINT before any thread exists (model loading may start some), so only the
  // waiter sees them; what to stop is armed once it exists.
  transport::StopOnSignal signals(
      [&](int sig) { GetLogger("worker")->info("signal {}: handing back and stopping", sig); });
  // "lodge-worker: <what>: <cause>", as `lodge` prints its errors: the status code name stays
  // in the log (--log-level debug).
  auto fail = [&](const Status& st) {
    GetLogger("worker")->debug("lodge-worker: {}", st.ToString());
    std::fprintf(stderr, "lodge-worker: %s\n", st.message().c_str());
    return st.code() == StatusCode::kInvalidArgument ? 2 : 1;
  };
  opt.global_tasks = !no_global_tasks;
  opt.heartbeat_interval = std::chrono::milliseconds(heartbeat_ms);
  opt.max_message_bytes = static_cast<size_t>(max_message_mb * (1 << 20));
  opt.reconnect_initial = std::chrono::milliseconds(reconnect_ms);
  opt.reconnect_max = std::chrono::milliseconds(std::max(reconnect_ms, reconnect_max_ms));
  if (!IsValidUtf8(opt.name)) {
    // READY carries it in a protobuf string, which the coordinator would refuse to parse.
    return fail(
        InvalidArgumentError("--name \"" + ToValidUtf8(opt.name) + "\" is not valid UTF-8"));
  }
  if (server_key.empty() != key.empty()) {
    return fail(InvalidArgumentError("--server-key and --key go together"));
  }
  if (!server_key.empty()) {
    auto pub = transport::ReadCurveKeyFile(server_key, /*public_only=*/true);
    if (!pub.ok()) return fail(pub.status());
    auto keys = transport::ReadCurveKeyFile(key);
    if (!keys.ok()) return fail(keys.status());
    opt.server_public_key = pub->public_key;
    opt.client_keys = *keys;
  }
  auto parsed_precision = nn::ops::ParsePrecision(precision);
  if (!parsed_precision.ok()) return fail(parsed_precision.status().WithContext("--precision"));
  auto executor = make_executor(model, *parsed_precision);
  if (!executor.ok()) return fail(executor.status().WithContext("--model " + model));

  transport::SystemClock clock;
  zmq::context_t context;
  Worker worker(context, executor->get(), &clock, opt);
  const Status st = signals.RunUntilStopped(worker);
  return st.ok() ? 0 : fail(st);
}

}  // namespace lodge::worker
