// lodge submit/status/list/workers/cancel/retry/delete/prune/wait/get/keygen: the job CLI over the
// lodge.v1 client protocol (proto/README.md). The coordinator address comes from --coordinator or
// LODGE_COORDINATOR; CURVE keys from --server-key/--key or LODGE_SERVER_KEY/LODGE_KEY.
// Tables follow kubectl/squeue (one row per job, fixed columns, no borders); --json prints the
// same data for scripts, with the table's state names and null for a time not known yet.
// `lodge status ID...` shows the given jobs, `lodge list [--state S] [--since D] [--limit N]`
// the coordinator's jobs; both take --watch (redraw on a terminal, as kubectl get -w). `lodge wait`
// exits kExitOk on SUCCEEDED, kExitFailure on FAILED and kExitCancelled on CANCELLED
// (cli/command.h); an unreachable coordinator is kExitUnavailable.
#include <poll.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "cli/command.h"
#include "cli/flag_conventions.h"
#include "cli/sampling_flags.h"
#include "cli/skeleton_flags.h"
#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "common/base/npy.h"
#include "common/base/tensor.h"
#include "common/base/utf8.h"
#include "common/bundle/bundle.h"
#include "common/features/music_features.h"
#include "common/motion_export/job_outputs.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/genre.h"
#include "common/pipeline/job_record.h"
#include "common/pipeline/numerics.h"
#include "common/pipeline_wire/job_spec_check.h"
#include "common/pipeline_wire/job_spec_convert.h"
#include "common/pipeline_wire/keyframe_convert.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/client.h"
#include "common/transport/curve.h"

namespace lodge::cli {
namespace {

constexpr int kWatchSliceMs = 2000;  // one `status --wait` long-poll
constexpr int kProgressBarWidth = 30;
constexpr auto kWatchInterval = std::chrono::seconds(2);  // `list --watch` refresh

struct ConnectionFlags {
  std::string coordinator;
  std::string server_key;  // .pub of the coordinator
  std::string key;         // our key pair
  int64_t timeout_ms = 10000;
  double max_message_mb = static_cast<double>(transport::kDefaultMaxMessageBytes) / (1 << 20);
};

void AddConnectionFlags(CLI::App* cmd, ConnectionFlags* f) {
  cmd->group(kCommandsCluster);
  cmd->add_option("--coordinator,-c", f->coordinator,
                  "coordinator client endpoint (tcp://host:5556)")
      ->envname("LODGE_COORDINATOR")
      ->group(kGroupCluster);
  cmd->add_option("--server-key", f->server_key, "CURVE: the coordinator's public key file (.pub)")
      ->envname("LODGE_SERVER_KEY")
      ->group(kGroupCluster);
  cmd->add_option("--key", f->key, "CURVE: this client's key pair file (lodge keygen)")
      ->envname("LODGE_KEY")
      ->group(kGroupCluster);
  cmd->add_option("--request-timeout", f->timeout_ms, "per-request timeout (30s, 500ms, ...)")
      ->transform(DurationMs())
      ->type_name("DURATION")
      ->default_str(FormatDuration(std::chrono::milliseconds(f->timeout_ms)))
      ->group(kGroupCluster);
  AddDeprecatedAlias(cmd, "--timeout-ms", "--request-timeout DURATION", &f->timeout_ms);
  cmd->add_option("--max-message-mb", f->max_message_mb,
                  "largest message sent or accepted (as the coordinator's)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber)
      ->group(kGroupCluster);
}

struct Session {
  zmq::context_t context;
  std::unique_ptr<transport::CoordinatorClient> client;
};

StatusOr<std::unique_ptr<Session>> Connect(const ConnectionFlags& f) {
  transport::ClientOptions opt;
  opt.endpoint = f.coordinator;
  opt.timeout_ms =
      static_cast<int>(std::min<int64_t>(f.timeout_ms, std::numeric_limits<int>::max()));
  opt.max_message_bytes = static_cast<size_t>(f.max_message_mb * (1 << 20));
  if (f.server_key.empty() != f.key.empty()) {
    return InvalidArgumentError("--server-key and --key go together");
  }
  if (!f.server_key.empty()) {
    LODGE_ASSIGN_OR_RETURN(auto pub, transport::ReadCurveKeyFile(f.server_key, true));
    LODGE_ASSIGN_OR_RETURN(auto keys, transport::ReadCurveKeyFile(f.key));
    opt.server_public_key = pub.public_key;
    opt.client_keys = keys;
  }
  auto s = std::make_unique<Session>();
  LODGE_ASSIGN_OR_RETURN(s->client, transport::CoordinatorClient::Connect(s->context, opt));
  return s;
}

bool IsTerminal(v1::JobState s) {
  return s == v1::JOB_SUCCEEDED || s == v1::JOB_FAILED || s == v1::JOB_CANCELLED;
}

// "45s", "12m", "3h", "2d" (kubectl AGE style).
std::string ShortDuration(double seconds) {
  if (seconds < 0) return "-";
  const auto s = static_cast<int64_t>(seconds);
  if (s < 120) return std::to_string(s) + "s";
  if (s < 7200) return std::to_string(s / 60) + "m";
  if (s < 172800) return std::to_string(s / 3600) + "h";
  return std::to_string(s / 86400) + "d";
}

double NowUnix() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// A time in seconds since the epoch, or null where the coordinator has none (0).
nlohmann::json UnixOrNull(double t) { return t > 0 ? nlohmann::json(t) : nlohmann::json(); }

// Seconds the job has run: from its global stage's start to its end (or now); -1 unknown
// (not started yet, or started by an earlier coordinator process).
double RunSeconds(const v1::JobInfo& j, double now) {
  if (j.started_unix() <= 0) return -1;
  return std::max(0.0, (j.finished_unix() > 0 ? j.finished_unix() : now) - j.started_unix());
}

// "3/6" windows; for a QUEUED job its global stage's steps, "global:120/400" ("global" before
// the stage reports a total).
std::string ProgressText(const v1::JobInfo& j) {
  if (j.state() == v1::JOB_QUEUED) {
    if (j.global_steps_total() <= 0) return "global";
    return "global:" + std::to_string(j.global_steps_done()) + "/" +
           std::to_string(j.global_steps_total());
  }
  return std::to_string(j.windows_done()) + "/" + std::to_string(j.windows_total());
}

nlohmann::json JobJson(const v1::JobInfo& j) {
  const double run = RunSeconds(j, NowUnix());
  nlohmann::json o = {
      {"job", j.job_id()},
      {"song", j.song()},
      {"state", transport::JobStateName(j.state())},
      {"windows_done", j.windows_done()},
      {"windows_total", j.windows_total()},
      {"global_steps_done",
       j.global_steps_total() > 0 ? nlohmann::json(j.global_steps_done()) : nlohmann::json()},
      {"global_steps_total",
       j.global_steps_total() > 0 ? nlohmann::json(j.global_steps_total()) : nlohmann::json()},
      {"retries", j.retries()},
      {"created_unix", UnixOrNull(j.created_unix())},
      {"started_unix", UnixOrNull(j.started_unix())},
      {"finished_unix", UnixOrNull(j.finished_unix())},
      {"run_seconds", run < 0 ? nlohmann::json() : nlohmann::json(run)},
      {"eta_seconds", j.eta_seconds() < 0 ? nlohmann::json() : nlohmann::json(j.eta_seconds())},
      // Absolute (the coordinator's --output-dir is made absolute), on the coordinator's host.
      {"output_path",
       j.output_path().empty() ? nlohmann::json() : nlohmann::json(j.output_path())}};
  if (j.has_error() && j.error().code() != v1::OK) {
    o["error"] = {{"code", v1::ErrorCode_Name(j.error().code())}, {"message", j.error().message()}};
  }
  // Canonical numerics (common/pipeline/numerics.h): the windows' workers', the coordinator's.
  const std::vector<std::string> windows(j.window_numerics().begin(), j.window_numerics().end());
  o["numerics"] = {{"windows", windows}, {"global", j.global_numerics()}};
  if (!j.waiting().empty()) o["waiting"] = j.waiting();
  return o;
}

// Rows aligned in columns three spaces apart (kubectl get).
void PrintTable(const std::vector<std::vector<std::string>>& rows) {
  std::vector<size_t> width(rows[0].size(), 0);
  for (const auto& r : rows) {
    for (size_t c = 0; c < r.size(); ++c) width[c] = std::max(width[c], r[c].size());
  }
  for (const auto& r : rows) {
    std::string line;
    for (size_t c = 0; c < r.size(); ++c) {
      line += r[c];
      if (c + 1 < r.size()) line += std::string(width[c] - r[c].size() + 3, ' ');
    }
    std::printf("%s\n", line.c_str());
  }
}

// AGE: since submit. RUNTIME: since the job's global stage started, to its end or now ("-"
// before it started or when the coordinator does not know: RunSeconds). PROGRESS:
// ProgressText.
void PrintJobTable(const std::vector<v1::JobInfo>& jobs) {
  const double now = NowUnix();
  std::vector<std::vector<std::string>> rows = {
      {"JOB", "SONG", "STATE", "PROGRESS", "RETRIES", "AGE", "RUNTIME", "ETA"}};
  for (const auto& j : jobs) {
    rows.push_back({j.job_id(), j.song(), transport::JobStateName(j.state()), ProgressText(j),
                    std::to_string(j.retries()), ShortDuration(now - j.created_unix()),
                    ShortDuration(RunSeconds(j, now)),
                    IsTerminal(j.state()) ? "-" : ShortDuration(j.eta_seconds())});
  }
  PrintTable(rows);
  for (const auto& j : jobs) {
    if (j.state() == v1::JOB_FAILED) {
      std::fprintf(stderr, "%s: %s\n", j.job_id().c_str(), j.error().message().c_str());
    }
    if (!j.waiting().empty()) {
      std::fprintf(stderr, "%s: waiting: %s\n", j.job_id().c_str(), j.waiting().c_str());
    }
  }
}

// The absolute path the coordinator opens for --shared-path; refused unless it is UTF-8 (a
// protobuf string field carries it, and a path cannot be repaired like a display name).
StatusOr<std::string> SharedPathOf(const std::filesystem::path& p) {
  std::string shared = std::filesystem::absolute(p).string();
  if (!IsValidUtf8(shared)) {
    return InvalidArgumentError("--shared-path " + ToValidUtf8(p.string()) +
                                ": the path is not valid UTF-8, which the coordinator's wire "
                                "cannot carry; rename the file or submit without --shared-path");
  }
  return shared;
}

// Submits `path`: a features .npy ((T, 35), from `lodge features`) or a song, whose features
// are computed here (the same features::ComputeMusicFeatures `lodge generate` uses).
StatusOr<std::string> SubmitOne(Session& s, const std::string& path, const v1::JobSpec& base,
                                bool by_path) {
  const std::filesystem::path p(path);
  v1::JobSpec spec = base;
  // The song is a display name: a Latin-1 file name is shown with U+FFFD, not refused.
  spec.set_song(ToValidUtf8(p.stem().string()));
  if (p.extension() != ".npy") {
    LODGE_ASSIGN_OR_RETURN(features::MusicFeatures mf, features::ComputeMusicFeatures(path));
    const MatrixRM feat = mf.ToFloat32();
    const auto npy = SerializeNpy(MakeNpyFloat32({feat.rows(), feat.cols()}, feat.data()));
    spec.set_features_npy(std::string(npy.begin(), npy.end()));
    // The song for --video: only a path on storage shared with the coordinator can be muxed.
    if (spec.video() && by_path) {
      LODGE_ASSIGN_OR_RETURN(std::string shared, SharedPathOf(p));
      spec.set_audio_path(std::move(shared));
    }
  } else if (by_path) {
    LODGE_ASSIGN_OR_RETURN(std::string shared, SharedPathOf(p));
    spec.set_features_path(std::move(shared));
  } else {
    LODGE_ASSIGN_OR_RETURN(std::string bytes, ReadFileString(path));
    spec.set_features_npy(std::move(bytes));
  }
  // The checks `lodge generate` makes, before the job is queued (the coordinator repeats them
  // with its model's config). A shared path is checked here only if it is a plain file this
  // client can read; the coordinator checks it in any case.
  std::error_code ec;
  if (!spec.features_npy().empty()) {
    LODGE_RETURN_IF_ERROR(
        transport::CheckJobSpecFeatures(spec, spec.features_npy(), bundle::PipelineConfig(),
                                        bundle::NetworkConfig().cond_dim, "features"));
  } else if (std::filesystem::is_regular_file(p, ec) &&
             std::filesystem::file_size(p, ec) <= transport::kDefaultMaxMessageBytes) {
    auto bytes = ReadFileString(path);
    if (bytes.ok()) {
      LODGE_RETURN_IF_ERROR(transport::CheckJobSpecFeatures(
          spec, *bytes, bundle::PipelineConfig(), bundle::NetworkConfig().cond_dim, "features"));
    }
  }
  v1::ClientRequest req;
  *req.mutable_submit()->mutable_spec() = spec;
  LODGE_ASSIGN_OR_RETURN(v1::ClientReply reply, s.client->Call(req));
  return reply.submit().job_id();
}

struct SubmitFlags {
  ConnectionFlags conn;
  std::vector<std::string> inputs;
  SamplingFlags sampling;
  bool shared = false;
  bool json = false;
  std::vector<std::string> exports;
  bool video = false;
};

// The JobSpec every input of one `lodge submit` shares: the options the sampling flags give
// (ResolveSampling, the mapping `lodge generate` uses; genre names and ids of the released
// bundles, "time" keyframes at their fps: every released LODGE bundle has the default, 30;
// the coordinator checks again with its model) and the outputs.
StatusOr<v1::JobSpec> BaseSpecOf(const SubmitFlags& f) {
  LODGE_ASSIGN_OR_RETURN(
      pipeline::GenerateOptions o,
      ResolveSampling(f.sampling, kFineDanceGenres, bundle::PipelineConfig().fps));
  LODGE_RETURN_IF_ERROR(ParseExportList(f.exports).status());
  v1::JobSpec base;
  transport::GenerateOptionsToJobSpec(o, &base);
  for (const std::string& e : f.exports) base.add_exports(e);
  base.set_video(f.video);
  return base;
}

// The songs of the inputs: files as given, each directory's songs (.npy features,
// .wav/.flac/.ogg/.mp3 audio) in name order; a directory without any is an error.
StatusOr<std::vector<std::string>> ExpandInputs(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const std::string& in : inputs) {
    std::error_code ec;
    if (!std::filesystem::is_directory(in, ec)) {
      files.push_back(in);
      continue;
    }
    std::vector<std::string> batch;
    for (const auto& e : std::filesystem::directory_iterator(in, ec)) {
      const std::string ext = e.path().extension().string();
      if (ext == ".npy" || ext == ".wav" || ext == ".flac" || ext == ".ogg" || ext == ".mp3") {
        batch.push_back(e.path().string());
      }
    }
    std::sort(batch.begin(), batch.end());
    if (batch.empty()) {
      return InvalidArgumentError("directory " + in +
                                  " holds no songs (.npy features, .wav/.flac/.ogg/.mp3 audio)");
    }
    files.insert(files.end(), batch.begin(), batch.end());
  }
  return files;
}

// Checks the flags and inputs, then submits each song: one id per line, or {"jobs": [...]}.
Status RunSubmit(const SubmitFlags& f) {
  LODGE_ASSIGN_OR_RETURN(const v1::JobSpec base, BaseSpecOf(f));
  LODGE_ASSIGN_OR_RETURN(const std::vector<std::string> files, ExpandInputs(f.inputs));
  LODGE_ASSIGN_OR_RETURN(std::unique_ptr<Session> s, Connect(f.conn));
  nlohmann::json out = nlohmann::json::array();
  for (const std::string& file : files) {
    auto id = SubmitOne(*s, file, base, f.shared);
    if (!id.ok()) return id.status().WithContext(file);
    if (f.json) {
      out.push_back({{"job", *id}, {"song", file}});
    } else {
      std::printf("%s\n", id->c_str());
    }
  }
  if (f.json) std::printf("%s\n", nlohmann::json({{"jobs", out}}).dump(2).c_str());
  return OkStatus();
}

void RegisterSubmit(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "submit", "submit songs (audio, features .npy, or directories of them: a batch)");
  cmd->footer(kKeyframesHelp);
  auto f = std::make_shared<SubmitFlags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("inputs", f->inputs,
                  "songs: audio files, .npy feature files, or directories (a batch)")
      ->required()
      ->group(kGroupInput);
  cmd->add_flag("--shared-path", f->shared,
                "send the path (storage shared with the coordinator), not the bytes")
      ->group(kGroupInput);
  AddSamplingFlags(cmd, &f->sampling);
  cmd->add_option("--export", f->exports,
                  "the coordinator also writes these next to <song>.npy (comma-separated)")
      ->delimiter(',')
      ->check(ExportFormatValidator())
      ->group(kGroupOutputs);
  cmd->add_flag("--video", f->video,
                "the coordinator also renders <song>.mp4 (with the song's audio if --shared-path "
                "and an audio input)")
      ->group(kGroupOutputs);
  cmd->add_flag("--json", f->json, "print {\"jobs\": [...]} instead of one id per line")
      ->group(kGroupOutputs);
  cmd->callback([f] {
    const Status st = RunSubmit(*f);
    if (!st.ok()) Fail("submit", st);
  });
}

// Waits `interval`; false once stdin is a pipe and it has been closed, which ends a `--watch`
// (scripts and tests stop one so: exit 0). A terminal, /dev/null or a file never ends it.
bool WaitUnlessStdinClosed(std::chrono::milliseconds interval) {
  struct stat st {};
  if (::fstat(STDIN_FILENO, &st) != 0 || !S_ISFIFO(st.st_mode)) {
    std::this_thread::sleep_for(interval);
    return true;
  }
  const auto deadline = std::chrono::steady_clock::now() + interval;
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return true;
    pollfd p{STDIN_FILENO, POLLIN, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left.count()));
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return true;
    char buf[256];
    const ssize_t n = ::read(STDIN_FILENO, buf, sizeof buf);  // input is ignored
    if (n == 0 || (n < 0 && errno != EINTR && errno != EAGAIN)) return false;
  }
}

// Shows `fetch()`'s jobs as a table or JSON; with `watch`, again after every `wait()` until
// `wait()` returns false or `fetch` says to stop (kubectl get -w: redrawn in place on a terminal,
// appended otherwise).
void ShowJobs(const std::string& cmd, bool json, bool watch, bool as_list,
              const std::function<StatusOr<std::vector<v1::JobInfo>>()>& fetch,
              const std::function<bool()>& wait) {
  const bool tty = ::isatty(STDOUT_FILENO) == 1;
  for (bool first = true;; first = false) {
    auto jobs = fetch();
    if (!jobs.ok()) Fail(cmd, jobs.status());
    if (watch && tty && !first) std::printf("\033[H\033[2J");  // home, clear: redraw
    if (json) {
      nlohmann::json arr = nlohmann::json::array();
      for (const auto& j : *jobs) arr.push_back(JobJson(j));
      const nlohmann::json out =
          as_list ? nlohmann::json({{"jobs", arr}}) : (arr.size() == 1 ? arr[0] : arr);
      std::printf("%s\n", out.dump(watch ? -1 : 2).c_str());
    } else if (jobs->empty()) {
      std::printf("no jobs\n");
    } else {
      PrintJobTable(*jobs);
    }
    std::fflush(stdout);
    const bool all_done = std::all_of(jobs->begin(), jobs->end(),
                                      [](const v1::JobInfo& j) { return IsTerminal(j.state()); });
    if (!watch || (!as_list && all_done)) return;
    if (!wait()) return;
  }
}

StatusOr<v1::JobState> ParseStateName(const std::string& name) {
  for (const v1::JobState s :
       {v1::JOB_QUEUED, v1::JOB_RUNNING, v1::JOB_SUCCEEDED, v1::JOB_FAILED, v1::JOB_CANCELLED}) {
    std::string lower = transport::JobStateName(s);
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return std::tolower(c); });
    if (name == lower || name == transport::JobStateName(s)) return s;
  }
  return InvalidArgumentError("--state " + name +
                              ": expected queued, running, succeeded, failed or cancelled");
}

void RegisterStatus(CLI::App& app) {
  auto* cmd = app.add_subcommand("status", "show the given jobs (`lodge list` shows every job)");
  struct Flags {
    ConnectionFlags conn;
    std::vector<std::string> jobs;
    bool json = false;
    bool watch = false;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("jobs", f->jobs, "job ids (one or more)")->group(kGroupInput);
  cmd->add_flag("--json", f->json, "machine-readable output (one object; an array for several ids)")
      ->group(kGroupOutputs);
  cmd->add_flag("-w,--watch", f->watch, "redraw on every change until all the jobs have ended")
      ->group(kGroupOutputs);
  cmd->callback([f] {
    if (f->jobs.empty()) {
      Fail("status",
           InvalidArgumentError("give one or more job ids (`lodge list` shows every job)"));
    }
    auto s = Connect(f->conn);
    if (!s.ok()) Fail("status", s.status());
    std::vector<v1::JobInfo> last;
    auto fetch = [&]() -> StatusOr<std::vector<v1::JobInfo>> {
      last.clear();
      for (const std::string& id : f->jobs) {
        v1::ClientRequest req;
        req.mutable_status()->set_job_id(id);
        LODGE_ASSIGN_OR_RETURN(v1::ClientReply reply, (*s)->client->Call(req));
        last.push_back(reply.status().job());
      }
      return last;
    };
    auto wait = [&]() -> bool {
      // Long-poll the first job still running: the reply comes on its next change (state or
      // windows), or after one slice.
      for (const v1::JobInfo& j : last) {
        if (IsTerminal(j.state())) continue;
        v1::ClientRequest req;
        req.mutable_status()->set_job_id(j.job_id());
        req.mutable_status()->set_wait_ms(kWatchSliceMs);
        req.mutable_status()->set_known_state(j.state());
        req.mutable_status()->set_known_windows_done(j.windows_done());
        (void)(*s)->client->Call(req);
        return true;
      }
      return true;
    };
    ShowJobs("status", f->json, f->watch, /*as_list=*/false, fetch, wait);
  });
}

void RegisterList(CLI::App& app) {
  auto* cmd = app.add_subcommand("list", "list the coordinator's jobs, oldest first");
  struct Flags {
    ConnectionFlags conn;
    std::vector<std::string> states;
    int64_t since_ms = 0;
    int limit = 0;
    bool json = false;
    bool watch = false;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("--state", f->states, "only jobs in these states (comma-separated)")
      ->delimiter(',')
      ->check(CLI::IsMember({"queued", "running", "succeeded", "failed", "cancelled"},
                            CLI::ignore_case))
      ->group(kGroupInput);
  cmd->add_option("--since", f->since_ms, "only jobs submitted within this long (1h, 30m, ...)")
      ->transform(DurationMs())
      ->type_name("DURATION")
      ->group(kGroupInput);
  cmd->add_option("--limit", f->limit, "only the newest N jobs (0: all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber)
      ->group(kGroupInput);
  cmd->add_flag("--json", f->json, "machine-readable output: {\"jobs\": [...]}")
      ->group(kGroupOutputs);
  cmd->add_flag("-w,--watch", f->watch,
                "redraw every 2 s until interrupted (or until stdin, if a pipe, is closed)")
      ->group(kGroupOutputs);
  cmd->callback([f] {
    std::vector<v1::JobState> states;
    for (const std::string& name : f->states) {
      std::string lower = name;
      std::transform(lower.begin(), lower.end(), lower.begin(),
                     [](unsigned char c) { return std::tolower(c); });
      auto st = ParseStateName(lower);
      if (!st.ok()) Fail("list", st.status());
      states.push_back(*st);
    }
    auto s = Connect(f->conn);
    if (!s.ok()) Fail("list", s.status());
    auto fetch = [&]() -> StatusOr<std::vector<v1::JobInfo>> {
      v1::ClientRequest req;
      req.mutable_list();
      const double now = NowUnix();
      std::vector<v1::JobInfo> out;
      // Every page, oldest first (the coordinator bounds each reply; ListRequest).
      do {
        LODGE_ASSIGN_OR_RETURN(v1::ClientReply reply, (*s)->client->Call(req));
        for (const v1::JobInfo& j : reply.list().jobs()) {
          if (!states.empty() && std::find(states.begin(), states.end(), j.state()) == states.end())
            continue;
          if (f->since_ms > 0 && now - j.created_unix() > f->since_ms / 1000.0) continue;
          out.push_back(j);
        }
        req.mutable_list()->set_page_token(reply.list().next_page_token());
      } while (!req.list().page_token().empty());
      if (f->limit > 0 && out.size() > static_cast<size_t>(f->limit)) {
        out.erase(out.begin(), out.end() - f->limit);  // the list is oldest first: keep the newest
      }
      return out;
    };
    auto wait = [] { return WaitUnlessStdinClosed(kWatchInterval); };
    ShowJobs("list", f->json, f->watch, /*as_list=*/true, fetch, wait);
  });
}

void RegisterWorkers(CLI::App& app) {
  auto* cmd = app.add_subcommand("workers", "list the connected workers, sorted by name");
  struct Flags {
    ConnectionFlags conn;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_flag("--json", f->json, "machine-readable output")->group(kGroupOutputs);
  cmd->callback([f] {
    auto s = Connect(f->conn);
    if (!s.ok()) Fail("workers", s.status());
    v1::ClientRequest req;
    req.mutable_workers();
    auto reply = (*s)->client->Call(req);
    if (!reply.ok()) Fail("workers", reply.status());
    const auto& ws = reply->workers();
    std::vector<v1::WorkerInfo> workers(ws.workers().begin(), ws.workers().end());
    std::sort(workers.begin(), workers.end(),
              [](const v1::WorkerInfo& a, const v1::WorkerInfo& b) { return a.name() < b.name(); });
    // "idle" or "busy k/n" (k of the worker's n segment slots in use).
    const auto state = [](const v1::WorkerInfo& w) {
      return w.busy() == 0
                 ? std::string("idle")
                 : "busy " + std::to_string(w.busy()) + "/" + std::to_string(w.capacity());
    };
    if (f->json) {
      nlohmann::json arr = nlohmann::json::array();
      for (const auto& w : workers) {
        arr.push_back(
            {{"name", w.name()},
             {"address", w.address().empty() ? nlohmann::json() : nlohmann::json(w.address())},
             {"model_hash", w.model_hash()},
             {"capacity", w.capacity()},
             {"threads", w.threads()},
             {"busy", w.busy()},
             {"state", state(w)},
             {"segments_done", w.segments_done()},
             {"last_seen_seconds_ago", w.last_seen_seconds_ago()},
             {"numerics", w.numerics()},
             {"numerics_fingerprint", pipeline::NumericsFingerprint(w.numerics())}});
      }
      std::printf(
          "%s\n",
          nlohmann::json({{"model_hash", ws.model_hash()}, {"workers", arr}}).dump(2).c_str());
      return;
    }
    if (workers.empty()) {
      std::printf("no workers\n");
      return;
    }
    std::vector<std::vector<std::string>> rows = {
        {"WORKER", "ADDRESS", "STATE", "THREADS", "DONE", "MODEL", "NUMERICS", "HEARTBEAT"}};
    for (const auto& w : workers) {
      char beat[32];
      std::snprintf(beat, sizeof beat, "%.1fs ago", w.last_seen_seconds_ago());
      rows.push_back({w.name(), w.address().empty() ? "-" : w.address(), state(w),
                      std::to_string(w.threads()), std::to_string(w.segments_done()),
                      w.model_hash().substr(0, 12), pipeline::NumericsFingerprint(w.numerics()),
                      beat});
    }
    PrintTable(rows);
    // The fingerprints' canonical forms, once each (a mixed cluster shows several).
    std::set<std::string> numerics;
    for (const auto& w : workers) numerics.insert(w.numerics());
    for (const std::string& n : numerics) {
      const char* text =
          n.empty() ? "(not reported: a worker older than numerics fingerprints)" : n.c_str();
      std::printf("numerics %s: %s\n", pipeline::NumericsFingerprint(n).c_str(), text);
    }
  });
}

void RegisterCancel(CLI::App& app) {
  auto* cmd = app.add_subcommand("cancel", "cancel a queued or running job");
  auto conn = std::make_shared<ConnectionFlags>();
  auto job = std::make_shared<std::string>();
  AddConnectionFlags(cmd, conn.get());
  cmd->add_option("job", *job, "job id")->required()->group(kGroupInput);
  cmd->callback([conn, job] {
    auto s = Connect(*conn);
    if (!s.ok()) Fail("cancel", s.status());
    v1::ClientRequest status;
    status.mutable_status()->set_job_id(*job);
    auto before = (*s)->client->Call(status);
    if (!before.ok()) Fail("cancel", before.status());
    const v1::JobState was = before->status().job().state();
    if (IsTerminal(was)) {
      Fail("cancel",
           FailedPreconditionError("job " + *job + " has already ended (" +
                                   transport::JobStateName(was) + "); nothing to cancel"));
    }
    v1::ClientRequest req;
    req.mutable_cancel()->set_job_id(*job);
    auto reply = (*s)->client->Call(req);
    if (!reply.ok()) Fail("cancel", reply.status());
    const v1::JobState now = reply->cancel().job().state();
    if (now != v1::JOB_CANCELLED) {
      Fail("cancel",
           FailedPreconditionError("job " + *job + " ended (" + transport::JobStateName(now) +
                                   ") before it could be cancelled"));
    }
    std::printf("%s %s\n", job->c_str(), transport::JobStateName(now));
  });
}

void RegisterRetry(CLI::App& app) {
  auto* cmd = app.add_subcommand("retry", "run a FAILED job again, keeping its finished windows");
  auto conn = std::make_shared<ConnectionFlags>();
  auto job = std::make_shared<std::string>();
  AddConnectionFlags(cmd, conn.get());
  cmd->add_option("job", *job, "job id")->required();
  cmd->callback([conn, job] {
    auto s = Connect(*conn);
    if (!s.ok()) Fail("retry", s.status());
    v1::ClientRequest req;
    req.mutable_retry()->set_job_id(*job);
    auto reply = (*s)->client->Call(req);
    if (!reply.ok()) Fail("retry", reply.status());
    std::printf("%s %s\n", job->c_str(), transport::JobStateName(reply->retry().job().state()));
  });
}

// Retention (proto/README.md "Retention"): `lodge delete JOB...` removes ended jobs (one
// request each: every id is tried, the exit code is the first failure's); `lodge prune` the
// ended jobs beyond --older-than and --keep. Each deleted job is printed as "<id> deleted".
void RegisterDelete(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "delete", "delete ended jobs: their record, window results and outputs on the coordinator");
  auto conn = std::make_shared<ConnectionFlags>();
  auto jobs = std::make_shared<std::vector<std::string>>();
  AddConnectionFlags(cmd, conn.get());
  cmd->add_option("job", *jobs, "job ids (a QUEUED or RUNNING job is refused: cancel it first)")
      ->required()
      ->group(kGroupInput);
  cmd->callback([conn, jobs] {
    auto s = Connect(*conn);
    if (!s.ok()) Fail("delete", s.status());
    Status first;
    for (const std::string& job : *jobs) {
      v1::ClientRequest req;
      req.mutable_delete_job()->set_job_id(job);
      auto reply = (*s)->client->Call(req);
      if (!reply.ok() && reply.status().code() == StatusCode::kUnavailable) {
        Fail("delete", reply.status());
      }
      if (!reply.ok()) {
        std::fprintf(stderr, "lodge delete: %s\n", reply.status().message().c_str());
        if (first.ok()) first = reply.status();
        continue;
      }
      std::printf("%s deleted\n", job.c_str());
    }
    std::fflush(stdout);
    if (!first.ok()) throw CLI::RuntimeError(ExitCodeFor(first));
  });
}

void RegisterPrune(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "prune", "delete the ended jobs older than --older-than and beyond the --keep newest");
  struct Flags {
    ConnectionFlags conn;
    int64_t older_than_ms = -1;
    int keep = -1;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("--older-than", f->older_than_ms, "jobs that ended at least this long ago (7d)")
      ->transform(DurationMs())
      ->type_name("DURATION")
      ->group(kGroupInput);
  cmd->add_option("--keep", f->keep, "keep this many most recently ended jobs")
      ->check(CLI::Range(0, std::numeric_limits<int>::max()))
      ->group(kGroupInput);
  cmd->callback([f] {
    if (f->older_than_ms < 0 && f->keep < 0) {
      Fail("prune", InvalidArgumentError("give --older-than DURATION, --keep N or both "
                                         "(--keep 0 deletes every ended job)"));
    }
    auto s = Connect(f->conn);
    if (!s.ok()) Fail("prune", s.status());
    v1::ClientRequest req;
    if (f->older_than_ms >= 0) {
      req.mutable_prune()->set_older_than_seconds(static_cast<double>(f->older_than_ms) / 1000);
    }
    if (f->keep >= 0) req.mutable_prune()->set_keep(f->keep);
    auto reply = (*s)->client->Call(req);
    if (!reply.ok()) Fail("prune", reply.status());
    for (const std::string& job : reply->prune().job_ids())
      std::printf("%s deleted\n", job.c_str());
    std::fprintf(stderr, "pruned %d job(s)\n", reply->prune().job_ids_size());
  });
}

void PrintProgress(const v1::JobInfo& j) {
  const int total = std::max(1, j.windows_total());
  const int filled = kProgressBarWidth * j.windows_done() / total;
  std::fprintf(stderr, "\r%s %-9s [%s%s] %d/%d  ETA %s   ", j.job_id().c_str(),
               transport::JobStateName(j.state()),
               std::string(static_cast<size_t>(filled), '#').c_str(),
               std::string(static_cast<size_t>(kProgressBarWidth - filled), '.').c_str(),
               j.windows_done(), j.windows_total(), ShortDuration(j.eta_seconds()).c_str());
  std::fflush(stderr);
}

void RegisterWait(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("wait", "wait until a job ends (exit 0 SUCCEEDED, 1 FAILED, 3 CANCELLED)");
  struct Flags {
    ConnectionFlags conn;
    std::string job;
    int64_t timeout_ms = 0;
    double old_timeout_s = 0;  // --timeout-s, deprecated
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("job", f->job, "job id")->required()->group(kGroupInput);
  cmd->add_option("--timeout", f->timeout_ms, "give up after this long (30s, 10m, ...; 0 = never)")
      ->transform(DurationMs())
      ->type_name("DURATION")
      ->default_str("0")
      ->group(kGroupCluster);
  AddDeprecatedAlias(cmd, "--timeout-s", "--timeout DURATION", &f->old_timeout_s);
  cmd->callback([f] {
    if (f->old_timeout_s > 0) f->timeout_ms = static_cast<int64_t>(f->old_timeout_s * 1000);
    const double timeout_s = f->timeout_ms / 1000.0;
    auto s = Connect(f->conn);
    if (!s.ok()) Fail("wait", s.status());
    const bool tty = isatty(STDERR_FILENO) != 0;
    const auto start = std::chrono::steady_clock::now();
    v1::JobInfo info;
    info.set_windows_done(-1);
    for (;;) {
      v1::ClientRequest req;
      req.mutable_status()->set_job_id(f->job);
      req.mutable_status()->set_wait_ms(kWatchSliceMs);
      req.mutable_status()->set_known_state(info.state());
      req.mutable_status()->set_known_windows_done(info.windows_done());
      auto reply = (*s)->client->Call(req);
      if (!reply.ok()) Fail("wait", reply.status());
      info = reply->status().job();
      if (tty) PrintProgress(info);
      if (IsTerminal(info.state())) break;
      if (timeout_s > 0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >
              timeout_s) {
        if (tty) std::fprintf(stderr, "\n");
        Fail("wait", DeadlineExceededError(
                         "job " + f->job + " still " + transport::JobStateName(info.state()) +
                         " after " + FormatDuration(std::chrono::milliseconds(f->timeout_ms))));
      }
    }
    if (tty) std::fprintf(stderr, "\n");
    std::printf("%s %s\n", f->job.c_str(), transport::JobStateName(info.state()));
    if (info.state() == v1::JOB_FAILED) {
      // Always kExitFailure, whatever the job's error code (kExitUnavailable means "no
      // coordinator", not "a worker was unavailable").
      GetLogger("cli")->debug("job {} error code {}", f->job,
                              v1::ErrorCode_Name(info.error().code()));
      std::fprintf(stderr, "lodge wait: job %s FAILED: %s\n", f->job.c_str(),
                   info.error().message().c_str());
      throw CLI::RuntimeError(kExitFailure);
    }
    if (info.state() == v1::JOB_CANCELLED)
      Fail("wait", CancelledError("job " + f->job + " was cancelled"));
  });
}

void RegisterGet(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "get", "download a finished job's motion into a directory (+ exports, video)");
  struct Flags {
    ConnectionFlags conn;
    std::string job;
    std::string out_dir;
    std::vector<std::string> exports;
    bool video = false;
    bool gif = false;
    std::string song;
    std::string up = motion::UpAxisName(motion::ExportOptions().up);
    SkeletonFlags skeleton;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("job", f->job, "job id")->required()->group(kGroupInput);
  cmd->add_option("--song", f->song, "the job's song file, muxed into the --video")
      ->group(kGroupInput);
  cmd->add_option("-o,--output", f->out_dir, "directory for <song>.npy (and the files below)")
      ->required()
      ->group(kGroupOutputs);
  cmd->add_option("--export", f->exports,
                  "also write these (comma-separated; `lodge export --help`)")
      ->delimiter(',')
      ->check(ExportFormatValidator())
      ->group(kGroupOutputs);
  AddUpAxisFlag(cmd, &f->up);
  cmd->add_flag("--video", f->video,
                "also render <song>.mp4 (with --song: its audio; needs ffmpeg)")
      ->group(kGroupOutputs);
  cmd->add_flag("--gif", f->gif, "with --video: also a small looping <song>.gif preview")
      ->group(kGroupOutputs);
  AddSkeletonFlags(cmd, &f->skeleton);
  cmd->callback([f] {
    auto formats = ParseExportList(f->exports);
    if (!formats.ok()) Fail("get", formats.status());
    auto up = motion::ParseUpAxis(f->up);
    if (!up.ok()) Fail("get", up.status());
    if (f->gif && !f->video) Fail("get", InvalidArgumentError("--gif needs --video"));
    auto s = Connect(f->conn);
    if (!s.ok()) Fail("get", s.status());
    v1::ClientRequest req;
    req.mutable_fetch()->set_job_id(f->job);
    auto reply = (*s)->client->Call(req);
    if (!reply.ok()) Fail("get", reply.status());
    const v1::JobInfo& info = reply->fetch().job();
    const std::string stem = std::filesystem::path(info.output_path()).stem().string();
    motion::JobOutputOptions out;
    out.basename = stem.empty() ? f->job : stem;
    out.formats = *formats;
    out.exports.up = *up;
    out.video = f->video;
    out.gif = f->gif;
    out.render.audio_path = f->song;
    // The job record the coordinator wrote (docs/job-record.md), with this copy's outputs;
    // the same file `lodge generate` writes for the same job, apart from "run".
    const std::string& record = reply->fetch().record_json();
    if (record.empty()) {
      GetLogger("cli")->warn("the coordinator sent no job record for job {}: no {}.json", f->job,
                             out.basename);
    } else {
      auto amended = pipeline::AmendJobRecord(record, RecordOutputsOf(f->exports, f->up, f->video),
                                              nullptr, "job record of " + f->job);
      if (!amended.ok()) Fail("get", amended.status());
      out.sidecar_json = *std::move(amended);
    }
    const std::string& bytes = reply->fetch().motion_npy();
    auto npy = ParseNpy(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(),
                        "motion of job " + f->job);
    if (!npy.ok()) Fail("get", npy.status());
    if (npy->shape.size() != 2 || npy->shape[1] != motion::kMotionDims) {
      Fail("get", DataLossError("motion of job " + f->job + " is " + npy->ShapeString() +
                                ", expected (T, 139)"));
    }
    motion::Motion m;
    m.frames = npy->shape[0];
    m.data = npy->ToFloat();
    motion::Skeleton skeleton = motion::DefaultSkeleton();
    if (!out.formats.empty() || out.video) {
      auto skel = ResolveSkeleton(f->skeleton);
      if (!skel.ok()) Fail("get", skel.status());
      skeleton = *skel;
    }
    WarnAboutMotion(m, "job " + f->job);
    auto files = motion::WriteJobOutputs(f->out_dir, m, skeleton, out);
    if (!files.ok()) Fail("get", files.status());
    for (const std::string& p : files->all)
      std::printf("%s\n", std::filesystem::absolute(p).string().c_str());
  });
}

void RegisterKeygen(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "keygen", "write a CURVE key pair: PREFIX.key (secret, 0600) and PREFIX.pub");
  auto prefix = std::make_shared<std::string>();
  auto force = std::make_shared<bool>(false);
  cmd->add_option("-o,--output", *prefix, "file prefix")->required();
  cmd->add_flag("--force", *force, "replace an existing PREFIX.key / PREFIX.pub");
  cmd->callback([prefix, force] {
    auto keys = transport::GenerateCurveKeyPair();
    if (!keys.ok()) Fail("keygen", keys.status());
    Status st = transport::WriteCurveKeyFiles(*prefix, *keys, *force);
    if (!st.ok()) Fail("keygen", st);
    std::printf("%s\n", keys->public_key.c_str());
  });
}

}  // namespace

void RegisterJobCommands(CLI::App& app) {
  RegisterSubmit(app);
  RegisterStatus(app);
  RegisterList(app);
  RegisterWorkers(app);
  RegisterCancel(app);
  RegisterRetry(app);
  RegisterDelete(app);  // retention
  RegisterPrune(app);
  RegisterWait(app);
  RegisterGet(app);
  RegisterKeygen(app);
  CLI::App* keygen = app.get_subcommand("keygen");
  keygen->group(kCommandsCluster);
  keygen->get_option("-o")->group(kGroupOutputs);
}

}  // namespace lodge::cli
