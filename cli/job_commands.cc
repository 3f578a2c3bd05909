// lodge submit/status/list/workers/cancel/wait/get/keygen: the job CLI over the lodge.v1
// client protocol (proto/README.md). The coordinator address comes from --coordinator or
// LODGE_COORDINATOR; CURVE keys from --server-key/--key or LODGE_SERVER_KEY/LODGE_KEY.
// Tables follow kubectl/squeue (one row per job, fixed columns, no borders); --json prints the
// same data for scripts. `lodge wait` exits kExitOk on SUCCEEDED, kExitFailure on FAILED and
// kExitCancelled on CANCELLED (cli/command.h); an unreachable coordinator is kExitUnavailable.
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <set>
#include <google/protobuf/util/json_util.h>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/command.h"
#include "cli/skeleton_flags.h"
#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/features/music_features.h"
#include "common/motion/job_outputs.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/numerics.h"
#include "common/transport/client.h"
#include "common/transport/curve.h"
#include "common/transport/keyframe_convert.h"
#include "common/transport/segment_convert.h"

namespace lodge::cli {
namespace {

constexpr int kDefaultGenre = 0;
constexpr int kWatchSliceMs = 2000;   // one `status --wait` long-poll
constexpr int kProgressBarWidth = 30;

struct ConnectionFlags {
  std::string coordinator;
  std::string server_key;  // .pub of the coordinator
  std::string key;         // our key pair
  int timeout_ms = 10000;
  double max_message_mb = static_cast<double>(transport::kDefaultMaxMessageBytes) / (1 << 20);
};

void AddConnectionFlags(CLI::App* cmd, ConnectionFlags* f) {
  cmd->add_option("--coordinator,-c", f->coordinator, "coordinator client endpoint (tcp://host:5556)")
      ->envname("LODGE_COORDINATOR");
  cmd->add_option("--server-key", f->server_key, "CURVE: the coordinator's public key file (.pub)")
      ->envname("LODGE_SERVER_KEY");
  cmd->add_option("--key", f->key, "CURVE: this client's key pair file (lodge keygen)")
      ->envname("LODGE_KEY");
  cmd->add_option("--timeout-ms", f->timeout_ms, "per-request timeout")->capture_default_str();
  cmd->add_option("--max-message-mb", f->max_message_mb, "largest message sent or accepted (as the coordinator's)")
      ->capture_default_str()->check(CLI::PositiveNumber);
}

struct Session {
  zmq::context_t context;
  std::unique_ptr<transport::CoordinatorClient> client;
};

StatusOr<std::unique_ptr<Session>> Connect(const ConnectionFlags& f) {
  transport::ClientOptions opt;
  opt.endpoint = f.coordinator;
  opt.timeout_ms = f.timeout_ms;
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

const char* StateName(v1::JobState s) {
  switch (s) {
    case v1::JOB_QUEUED: return "QUEUED";
    case v1::JOB_RUNNING: return "RUNNING";
    case v1::JOB_SUCCEEDED: return "SUCCEEDED";
    case v1::JOB_FAILED: return "FAILED";
    case v1::JOB_CANCELLED: return "CANCELLED";
    default: return "UNKNOWN";
  }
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

nlohmann::json JobJson(const v1::JobInfo& j) {
  nlohmann::json o = {{"job", j.job_id()},
                      {"song", j.song()},
                      {"state", StateName(j.state())},
                      {"windows_done", j.windows_done()},
                      {"windows_total", j.windows_total()},
                      {"retries", j.retries()},
                      {"created_unix", j.created_unix()},
                      {"finished_unix", j.finished_unix()},
                      {"eta_seconds", j.eta_seconds() < 0 ? nlohmann::json() : nlohmann::json(j.eta_seconds())},
                      {"output_path", j.output_path()}};
  if (j.has_error() && j.error().code() != v1::OK) {
    o["error"] = {{"code", v1::ErrorCode_Name(j.error().code())}, {"message", j.error().message()}};
  }
  // Canonical numerics (common/pipeline/numerics.h): the windows' workers', the coordinator's.
  const std::vector<std::string> windows(j.window_numerics().begin(), j.window_numerics().end());
  o["numerics"] = {{"windows", windows}, {"global", j.global_numerics()}};
  if (!j.waiting().empty()) o["waiting"] = j.waiting();
  return o;
}

void PrintJobTable(const std::vector<v1::JobInfo>& jobs) {
  const double now = NowUnix();
  std::vector<std::vector<std::string>> rows = {
      {"JOB", "SONG", "STATE", "WINDOWS", "RETRIES", "AGE", "ETA"}};
  for (const auto& j : jobs) {
    const double end = j.finished_unix() > 0 ? j.finished_unix() : now;
    rows.push_back({j.job_id(), j.song(), StateName(j.state()),
                    std::to_string(j.windows_done()) + "/" + std::to_string(j.windows_total()),
                    std::to_string(j.retries()), ShortDuration(end - j.created_unix()),
                    IsTerminal(j.state()) ? "-" : ShortDuration(j.eta_seconds())});
  }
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
  for (const auto& j : jobs) {
    if (j.state() == v1::JOB_FAILED) {
      std::fprintf(stderr, "%s: %s\n", j.job_id().c_str(), j.error().message().c_str());
    }
    if (!j.waiting().empty()) {
      std::fprintf(stderr, "%s: waiting: %s\n", j.job_id().c_str(), j.waiting().c_str());
    }
  }
}

// Submits `path`: a features .npy ((T, 35), from `lodge features`) or a song, whose features
// are computed here (the same features::ComputeMusicFeatures `lodge generate` uses).
StatusOr<std::string> SubmitOne(Session& s, const std::string& path, const v1::JobSpec& base,
                                bool by_path) {
  const std::filesystem::path p(path);
  v1::JobSpec spec = base;
  spec.set_song(p.stem().string());
  if (p.extension() != ".npy") {
    LODGE_ASSIGN_OR_RETURN(features::MusicFeatures mf, features::ComputeMusicFeatures(path));
    const MatrixRM feat = mf.ToFloat32();
    const auto npy = SerializeNpy(MakeNpyFloat32({feat.rows(), feat.cols()}, feat.data()));
    spec.set_features_npy(std::string(npy.begin(), npy.end()));
    // The song for --video: only a path on storage shared with the coordinator can be muxed.
    if (spec.video() && by_path) spec.set_audio_path(std::filesystem::absolute(p).string());
  } else if (by_path) {
    spec.set_features_path(std::filesystem::absolute(p).string());
  } else {
    LODGE_ASSIGN_OR_RETURN(std::string bytes, ReadFileString(path));
    spec.set_features_npy(std::move(bytes));
  }
  v1::ClientRequest req;
  *req.mutable_submit()->mutable_spec() = spec;
  LODGE_ASSIGN_OR_RETURN(v1::ClientReply reply, s.client->Call(req));
  return reply.submit().job_id();
}

void RegisterSubmit(CLI::App& app) {
  auto* cmd = app.add_subcommand("submit", "submit songs (audio, features .npy, or directories of them: a batch)");
  struct Flags {
    ConnectionFlags conn;
    std::vector<std::string> inputs;
    int genre = kDefaultGenre;
    uint64_t seed = 0;
    std::optional<float> soft;
    std::optional<int> steps;
    bool shared = false;
    bool json = false;
    std::string noise = random::NoiseGeneratorName(pipeline::GenerateOptions().generator);
    std::string sampler = "ddim";
    std::string compat = pipeline::CompatModeName(pipeline::GenerateOptions().mode);
    std::string keyframes;
    std::vector<std::string> exports;
    bool video = false;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("inputs", f->inputs, "songs: audio files, .npy feature files, or directories (a batch)")->required();
  cmd->add_option("--genre", f->genre, "genre index [0, 16)")->capture_default_str();
  cmd->add_option("--seed", f->seed, "noise seed")->capture_default_str();
  cmd->add_option("--soft", f->soft, "soft-guidance fraction [0, 1] (default: the sampler's)");
  cmd->add_option("--steps", f->steps, "DDIM steps of both stages (default: the sampler's)");
  cmd->add_option("--sampler", f->sampler, "ddim|ddpm (local stage)")->capture_default_str();
  cmd->add_option("--noise", f->noise, "philox|ctrnorm1")->capture_default_str();
  cmd->add_option("--compat", f->compat, "improved|official")->capture_default_str();
  cmd->add_option("--keyframes", f->keyframes,
                  "JSON file of poses to pin (common/pipeline/keyframes.h; resolved here, sent in the job)");
  cmd->add_option("--export", f->exports,
                  "the coordinator also writes these next to <song>.npy: bvh, smplx-npz, joints (comma-separated)")
      ->delimiter(',');
  cmd->add_flag("--video", f->video,
                "the coordinator also renders <song>.mp4 (with the song's audio if --shared-path and an audio input)");
  cmd->add_flag("--shared-path", f->shared, "send the path (storage shared with the coordinator), not the bytes");
  cmd->add_flag("--json", f->json, "print {\"jobs\": [...]} instead of one id per line");
  cmd->callback([f] {
    // The same flag -> option mapping as `lodge generate` (cli/generate_command.cc).
    auto generator = random::ParseNoiseGenerator(f->noise, "--noise");
    if (!generator.ok()) Fail("submit", generator.status());
    auto compat = pipeline::ParseCompatMode(f->compat, "--compat");
    if (!compat.ok()) Fail("submit", compat.status());
    diffusion::SamplerOptions sampler = pipeline::DefaultLocalSamplerOptions();
    auto kind = diffusion::ParseSamplerKind(f->sampler, "--sampler");
    if (!kind.ok()) Fail("submit", kind.status());
    sampler.kind = *kind;
    if (sampler.kind == diffusion::SamplerKind::kDdpm) sampler.guidance = diffusion::GuidanceSchedule::kDdpmClip;
    if (f->steps) {
      if (sampler.kind == diffusion::SamplerKind::kDdpm) {
        Fail("submit", InvalidArgumentError("--steps applies to --sampler ddim only"));
      }
      sampler.steps = *f->steps;
    }
    if (f->soft) sampler.soft = *f->soft;
    Status valid = diffusion::ValidateSamplerOptions(sampler);
    if (!valid.ok()) Fail("submit", valid.WithContext("--steps/--soft"));
    auto export_formats = ParseExportList(f->exports);
    if (!export_formats.ok()) Fail("submit", export_formats.status());
    std::vector<pipeline::Keyframe> keyframes;
    if (!f->keyframes.empty()) {
      // "time" keys use the bundle's fps; every released LODGE bundle has the default (30).
      auto k = pipeline::LoadKeyframes(f->keyframes, bundle::PipelineConfig().fps);
      if (!k.ok()) Fail("submit", k.status());
      keyframes = std::move(*k);
    }
    std::vector<std::string> files;
    for (const std::string& in : f->inputs) {
      std::error_code ec;
      if (std::filesystem::is_directory(in, ec)) {
        std::vector<std::string> batch;
        for (const auto& e : std::filesystem::directory_iterator(in, ec)) {
          const std::string ext = e.path().extension().string();
          if (ext == ".npy" || ext == ".wav" || ext == ".flac" || ext == ".ogg" || ext == ".mp3") {
            batch.push_back(e.path().string());
          }
        }
        std::sort(batch.begin(), batch.end());
        if (batch.empty()) Fail("submit", InvalidArgumentError("directory " + in + " holds no songs (.npy features, .wav/.flac/.ogg/.mp3 audio)"));
        files.insert(files.end(), batch.begin(), batch.end());
      } else {
        files.push_back(in);
      }
    }
    auto s = Connect(f->conn);
    if (!s.ok()) Fail("submit", s.status());
    v1::JobSpec base;
    base.set_genre(f->genre);
    base.set_seed(f->seed);
    base.set_noise(static_cast<v1::NoiseGenerator>(static_cast<int>(*generator)));
    base.set_compat(pipeline::CompatModeName(*compat));
    transport::SamplerOptionsToProto(sampler, base.mutable_sampler());
    if (f->steps) base.set_global_steps(*f->steps);
    for (const pipeline::Keyframe& k : keyframes) transport::KeyframeToProto(k, base.add_keyframes());
    for (const std::string& e : f->exports) base.add_exports(e);
    base.set_video(f->video);
    nlohmann::json out = nlohmann::json::array();
    for (const std::string& file : files) {
      auto id = SubmitOne(**s, file, base, f->shared);
      if (!id.ok()) Fail("submit", id.status().WithContext(file));
      if (f->json) out.push_back({{"job", *id}, {"song", file}});
      else std::printf("%s\n", id->c_str());
    }
    if (f->json) std::printf("%s\n", nlohmann::json({{"jobs", out}}).dump(2).c_str());
  });
}

void RegisterStatusAndList(CLI::App& app) {
  for (const char* name : {"status", "list"}) {
    const bool is_status = std::string(name) == "status";
    auto* cmd = app.add_subcommand(name, is_status ? "show a job (or all jobs)" : "list all jobs");
    struct Flags {
      ConnectionFlags conn;
      std::string job;
      bool json = false;
    };
    auto f = std::make_shared<Flags>();
    AddConnectionFlags(cmd, &f->conn);
    if (is_status) cmd->add_option("job", f->job, "job id (default: every job)");
    cmd->add_flag("--json", f->json, "machine-readable output");
    cmd->callback([f, name] {
      auto s = Connect(f->conn);
      if (!s.ok()) Fail(name, s.status());
      std::vector<v1::JobInfo> jobs;
      v1::ClientRequest req;
      if (!f->job.empty()) req.mutable_status()->set_job_id(f->job);
      else req.mutable_list();
      auto reply = (*s)->client->Call(req);
      if (!reply.ok()) Fail(name, reply.status());
      if (!f->job.empty()) jobs.push_back(reply->status().job());
      else jobs.assign(reply->list().jobs().begin(), reply->list().jobs().end());
      if (f->json) {
        nlohmann::json arr = nlohmann::json::array();
        for (const auto& j : jobs) arr.push_back(JobJson(j));
        std::printf("%s\n", (f->job.empty() ? nlohmann::json({{"jobs", arr}}) : arr[0]).dump(2).c_str());
      } else {
        PrintJobTable(jobs);
      }
    });
  }
}

void RegisterWorkers(CLI::App& app) {
  auto* cmd = app.add_subcommand("workers", "list the connected workers");
  struct Flags {
    ConnectionFlags conn;
    bool json = false;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_flag("--json", f->json, "machine-readable output");
  cmd->callback([f] {
    auto s = Connect(f->conn);
    if (!s.ok()) Fail("workers", s.status());
    v1::ClientRequest req;
    req.mutable_workers();
    auto reply = (*s)->client->Call(req);
    if (!reply.ok()) Fail("workers", reply.status());
    const auto& ws = reply->workers();
    if (f->json) {
      nlohmann::json arr = nlohmann::json::array();
      for (const auto& w : ws.workers()) {
        arr.push_back({{"name", w.name()}, {"model_hash", w.model_hash()}, {"capacity", w.capacity()},
                       {"threads", w.threads()}, {"busy", w.busy()}, {"segments_done", w.segments_done()},
                       {"last_seen_seconds_ago", w.last_seen_seconds_ago()},
                       {"numerics", w.numerics()},
                       {"numerics_fingerprint", pipeline::NumericsFingerprint(w.numerics())}});
      }
      std::printf("%s\n", nlohmann::json({{"model_hash", ws.model_hash()}, {"workers", arr}}).dump(2).c_str());
      return;
    }
    std::printf("%-28s %-14s %8s %7s %5s %6s %9s  %-13s\n", "WORKER", "MODEL", "CAPACITY",
                "THREADS", "BUSY", "DONE", "LAST-SEEN", "NUMERICS");
    for (const auto& w : ws.workers()) {
      std::printf("%-28s %-14s %8d %7d %5d %6d %8.1fs  %-13s\n", w.name().c_str(),
                  w.model_hash().substr(0, 12).c_str(), w.capacity(), w.threads(), w.busy(),
                  w.segments_done(), w.last_seen_seconds_ago(),
                  pipeline::NumericsFingerprint(w.numerics()).c_str());
    }
    // The fingerprints' canonical forms, once each (a mixed cluster shows several).
    std::set<std::string> numerics;
    for (const auto& w : ws.workers()) numerics.insert(w.numerics());
    for (const std::string& n : numerics) {
      const char* text = n.empty() ? "(not reported: a worker older than numerics fingerprints)"
                                   : n.c_str();
      std::printf("numerics %s: %s\n", pipeline::NumericsFingerprint(n).c_str(), text);
    }
  });
}

void RegisterCancel(CLI::App& app) {
  auto* cmd = app.add_subcommand("cancel", "cancel a job");
  auto conn = std::make_shared<ConnectionFlags>();
  auto job = std::make_shared<std::string>();
  AddConnectionFlags(cmd, conn.get());
  cmd->add_option("job", *job, "job id")->required();
  cmd->callback([conn, job] {
    auto s = Connect(*conn);
    if (!s.ok()) Fail("cancel", s.status());
    v1::ClientRequest req;
    req.mutable_cancel()->set_job_id(*job);
    auto reply = (*s)->client->Call(req);
    if (!reply.ok()) Fail("cancel", reply.status());
    std::printf("%s %s\n", job->c_str(), StateName(reply->cancel().job().state()));
  });
}

void PrintProgress(const v1::JobInfo& j) {
  const int total = std::max(1, j.windows_total());
  const int filled = kProgressBarWidth * j.windows_done() / total;
  std::fprintf(stderr, "\r%s %-9s [%s%s] %d/%d  ETA %s   ", j.job_id().c_str(), StateName(j.state()),
               std::string(static_cast<size_t>(filled), '#').c_str(),
               std::string(static_cast<size_t>(kProgressBarWidth - filled), '.').c_str(),
               j.windows_done(), j.windows_total(), ShortDuration(j.eta_seconds()).c_str());
  std::fflush(stderr);
}

void RegisterWait(CLI::App& app) {
  auto* cmd = app.add_subcommand("wait", "wait until a job ends (exit 0 SUCCEEDED, 1 FAILED, 3 CANCELLED)");
  struct Flags {
    ConnectionFlags conn;
    std::string job;
    double timeout_s = 0;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("job", f->job, "job id")->required();
  cmd->add_option("--timeout-s", f->timeout_s, "give up after this long (0 = never)")->capture_default_str();
  cmd->callback([f] {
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
      if (f->timeout_s > 0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > f->timeout_s) {
        if (tty) std::fprintf(stderr, "\n");
        Fail("wait", DeadlineExceededError("job " + f->job + " still " + StateName(info.state()) +
                                           " after " + std::to_string(f->timeout_s) + " s"));
      }
    }
    if (tty) std::fprintf(stderr, "\n");
    std::printf("%s %s\n", f->job.c_str(), StateName(info.state()));
    if (info.state() == v1::JOB_FAILED) {
      // Always kExitFailure, whatever the job's error code (kExitUnavailable means "no
      // coordinator", not "a worker was unavailable").
      std::fprintf(stderr, "lodge wait: job %s FAILED: %s: %s\n", f->job.c_str(),
                   v1::ErrorCode_Name(info.error().code()).c_str(), info.error().message().c_str());
      throw CLI::RuntimeError(kExitFailure);
    }
    if (info.state() == v1::JOB_CANCELLED) Fail("wait", CancelledError("job " + f->job + " was cancelled"));
  });
}

void RegisterGet(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "get", "download a finished job's motion into a directory (+ exports, video: common/motion/job_outputs.h)");
  struct Flags {
    ConnectionFlags conn;
    std::string job;
    std::string out_dir;
    std::vector<std::string> exports;
    bool video = false;
    bool gif = false;
    std::string song;
    SkeletonFlags skeleton;
  };
  auto f = std::make_shared<Flags>();
  AddConnectionFlags(cmd, &f->conn);
  cmd->add_option("job", f->job, "job id")->required();
  cmd->add_option("-o,--output", f->out_dir, "directory for <song>.npy (and the files below)")->required();
  cmd->add_option("--export", f->exports, "also write these: bvh, smplx-npz, joints (comma-separated)")
      ->delimiter(',');
  cmd->add_flag("--video", f->video, "also render <song>.mp4 (with --song: its audio; needs ffmpeg)");
  cmd->add_flag("--gif", f->gif, "with --video: also a small looping <song>.gif preview");
  cmd->add_option("--song", f->song, "the job's song file, muxed into the --video");
  AddSkeletonFlags(cmd, &f->skeleton);
  cmd->callback([f] {
    auto formats = ParseExportList(f->exports);
    if (!formats.ok()) Fail("get", formats.status());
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
    out.video = f->video;
    out.gif = f->gif;
    out.render.audio_path = f->song;
    // The sidecar: the coordinator's record of the job (lodge.v1.JobInfo as JSON).
    google::protobuf::util::JsonPrintOptions jopt;
    jopt.add_whitespace = true;
    jopt.preserve_proto_field_names = true;
    if (!google::protobuf::util::MessageToJsonString(info, &out.sidecar_json, jopt).ok()) out.sidecar_json.clear();
    const std::string& bytes = reply->fetch().motion_npy();
    auto npy = ParseNpy(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), "motion of job " + f->job);
    if (!npy.ok()) Fail("get", npy.status());
    if (npy->shape.size() != 2 || npy->shape[1] != motion::kMotionDims) {
      Fail("get", DataLossError("motion of job " + f->job + " is " + npy->ShapeString() + ", expected (T, 139)"));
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
    auto files = motion::WriteJobOutputs(f->out_dir, m, skeleton, out);
    if (!files.ok()) Fail("get", files.status());
    for (const std::string& p : files->all) std::printf("%s\n", p.c_str());
  });
}

void RegisterKeygen(CLI::App& app) {
  auto* cmd = app.add_subcommand("keygen", "write a CURVE key pair: PREFIX.key (secret, 0600) and PREFIX.pub");
  auto prefix = std::make_shared<std::string>();
  cmd->add_option("-o,--output", *prefix, "file prefix")->required();
  cmd->callback([prefix] {
    auto keys = transport::GenerateCurveKeyPair();
    if (!keys.ok()) Fail("keygen", keys.status());
    Status st = transport::WriteCurveKeyFiles(*prefix, *keys);
    if (!st.ok()) Fail("keygen", st);
    std::printf("%s\n", keys->public_key.c_str());
  });
}

}  // namespace

void RegisterJobCommands(CLI::App& app) {
  RegisterSubmit(app);
  RegisterStatusAndList(app);
  RegisterWorkers(app);
  RegisterCancel(app);
  RegisterWait(app);
  RegisterGet(app);
  RegisterKeygen(app);
}

}  // namespace lodge::cli
