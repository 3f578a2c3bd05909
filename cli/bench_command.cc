// `lodge bench`: how fast this machine makes dances (in the spirit of llama-bench).
//
//   lodge bench [-m M.safetensors] [--threads N] [--precision fp32|bf16]
//               [--backend onednn|eigen] [--json] [--skip-dance] [--must-show] [--iters K]
//
// Without -m a random full-size bundle (`lodge convert --random --preset full`) is written to a
// temp dir and removed at the end. Prints a markdown table (or, with --json, one JSON object):
//   gemm_ceiling   the GEMM library alone on the dense products of one local forward (the
//                  model's shapes and counts, same threads, precision and backend, each product
//                  with its own weights as in the model); gemm_ceiling_hot: the same with one
//                  weight matrix per shape, repeated, so in cache (CeilingRounds). The ceilings
//                  and the forwards are measured interleaved (RunInterleaved), --iters turns of
//                  3 rounds each, best round of each
//   local_forward, global_forward   one network pass (uncond + cond of one step, averaged),
//                  GFLOP/s and share of the ceiling
//   local_window   one local window, DDIM steps of the default sampler (50), all threads on it
//   dance          a 1024-frame (34.1 s) song end to end (pipeline::Generate: global stage +
//                  4 local windows, the compute of `lodge generate` without its in-process
//                  cluster), real-time factor and dances per core-hour
//   features       the 35-dim music features of a synthesised 3-minute 44.1 kHz song
//   peak_rss       peak RSS of the process that loaded the model and ran the dance (the
//                  global and the local stage: an upper bound of a worker's), and its ratio to
//                  the bundle size
//   must_show      (--must-show) issue 10's "must show" items in one object: the dance at fp32
//                  and bf16 on 1 and 2 threads (each in its own child process), the local
//                  forward's share of the ceiling at both precisions (--threads threads), the
//                  largest peak RSS over the bundle, each next to its target
// The dance and the window run in a child process (fork before any thread exists) so that its
// peak RSS is its own. --backend changes the ceiling and the forwards (the dance always uses
// oneDNN, the product backend).
//
// FLOPs (multiply-add = 2) come from the shapes (ForwardFlops below): per decoder layer of a
// pass with L query rows, D = latent_dim, F = ff_size, Lc music rows, n tail rows:
//   self-attention  2L(2D)D (Q|K) + 2LDD (V) + 2LLD (scores) + 2LLD (PV) + 2LDD (out)
//   cross-attention 2LDD (Q) + 2*2nDD (tail K, V) + 2L(Lc+n)D (scores) + 2L(Lc+n)D (PV) + 2LDD
//   feed-forward    2LFD + 2LDF
// plus input/final projections 2*L*nfeats*D each (local: the refine pair, 2 more) and the
// one-row products (time MLP, FiLM 3 x 2(2D)D per layer, style mapping). A step's cond pass
// takes the input projection and layer 0's self-attention from its uncond pass (same x_t), so
// the forwards' GFLOP/s count the FLOPs a pass performs on average (StepPassFlops), not
// twice a full pass.
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "cli/command.h"
#include "cli/flag_conventions.h"
#include "common/base/logging.h"
#include "common/bundle/config.h"
#include "common/convert/random_bundle.h"
#include "common/features/music_features.h"
#include "common/nn/ops/gemm.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/model.h"
#include "common/pipeline/thread_pool.h"

namespace lodge::cli {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

constexpr int kDanceFrames = 1024;  // 34.1 s at 30 fps: one global window, 4 local
constexpr double kFps = 30.0;
constexpr double kSongSeconds = 180.0;  // the features benchmark song
constexpr int kSongRate = 44100;

struct BenchFlags {
  std::string model;
  int threads = 0;
  std::string precision = "fp32";
  std::string backend = "onednn";
  bool json = false;
  bool skip_dance = false;
  bool must_show = false;
  int iters = 3;
};

// One dense product of a pass: (rows, out, in) and how many times a pass runs it.
struct DenseShape {
  int64_t m, n, k, count;
};

// The multi-row dense products of one pass (what the GEMM library runs with weights).
std::vector<DenseShape> DenseShapes(const bundle::NetworkConfig& c, int64_t rows, bool local) {
  const int64_t d = c.latent_dim, f = c.ff_size, layers = c.num_layers;
  std::vector<DenseShape> s = {
      {rows, 2 * d, d, layers},  // self Q|K
      {rows, d, d, 4 * layers},  // self V, self out, cross Q, cross out
      {rows, f, d, layers},      // linear1
      {rows, d, f, layers},      // linear2
      {rows, d, c.nfeats, 1},    // input_projection
      {rows, c.nfeats, d, 1},    // final_layer
  };
  if (local) {
    s.push_back({rows, d, c.nfeats, 1});  // refine_input_projection1
    s.push_back({rows, c.nfeats, d, 1});  // refine_final_layer1
  }
  return s;
}

double DenseFlops(const std::vector<DenseShape>& shapes) {
  double f = 0;
  for (const DenseShape& s : shapes) f += 2.0 * s.m * s.n * s.k * s.count;
  return f;
}

// Every FLOP of one pass (see the header).
double ForwardFlops(const bundle::NetworkConfig& c, int64_t rows, bool local) {
  const double d = c.latent_dim, lq = static_cast<double>(rows), lc = c.seq_len;
  const double tail = local ? 3 : 2;
  double per_layer = 2 * lq * lq * d * 2             // self scores + PV
                     + 2 * 2 * tail * d * d          // cross tail K, V
                     + 2 * lq * (lc + tail) * d * 2  // cross scores + PV
                     + 3 * 2 * (2 * d) * d;          // FiLM (one row)
  double f = DenseFlops(DenseShapes(c, rows, local)) + per_layer * c.num_layers;
  f += 2 * d * 4 * d + 2 * 4 * d * d + 2 * 4 * d * 2 * d;  // time MLP, to_time_cond/tokens
  if (local) f += 2 * c.style_dim * d + 3 * 2 * d * d;     // style mapping
  return f;
}

// The FLOPs of the prefix that the cond pass of a step takes from the uncond one
// (nn/models/decoder_core.h): input_projection and layer 0's self-attention sublayer.
double SharedPrefixFlops(const bundle::NetworkConfig& c, int64_t rows) {
  const double d = c.latent_dim, lq = static_cast<double>(rows);
  return 2 * lq * c.nfeats * d                        // input_projection
         + 2 * lq * (2 * d) * d + 2 * lq * d * d * 2  // Q|K, V, out_proj
         + 2 * lq * lq * d * 2;                       // scores + PV
}

// The FLOPs one pass of a step performs on average: (uncond + cond - shared prefix) / 2.
double StepPassFlops(const bundle::NetworkConfig& c, int64_t rows, bool local) {
  return ForwardFlops(c, rows, local) - SharedPrefixFlops(c, rows) / 2;
}

MatrixRM RandomMatrix(int64_t rows, int64_t cols, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  MatrixRM m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

// Which weights the ceiling's products read. kModel: every repetition of a shape its own
// weight matrix and bias, as a forward reads every layer's own (the weight bytes a pass
// streams; the activation of each shape is one matrix, hot in cache as in a forward). kHot: one
// weight matrix per shape, repeated (in cache after the first use): the library's peak on
// these shapes, which no forward can reach with its 37 MB (bf16) of distinct weights.
enum class CeilingOperands { kModel, kHot };

// One round of the GEMM library alone on `shapes` (random operands, made here; the first round,
// which creates the primitives, is run here too): returns a function that runs one more round
// and returns its seconds.
std::function<double()> CeilingRounds(const std::vector<DenseShape>& shapes, int threads,
                                      nn::ops::Precision p, nn::ops::GemmBackend backend,
                                      CeilingOperands operands) {
  struct Weight {
    MatrixRM w, bias;
    std::vector<nn::ops::Bf16> wb;
    nn::ops::PackedBf16Weight packed;  // bf16: the inner-product blocks, as the model packs
  };
  struct Operands {
    MatrixRM x, y;
    std::vector<Weight> weights;  // count (kModel) or 1 (kHot)
  };
  struct State {
    State(int threads, nn::ops::GemmBackend backend) : ws(threads, backend) {}
    nn::ops::GemmWorkspace ws;
    std::vector<DenseShape> shapes;
    std::vector<Operands> ops;
  };
  auto st = std::make_shared<State>(threads, backend);
  st->shapes = shapes;
  st->ops.resize(shapes.size());
  uint32_t seed = 1;
  for (size_t i = 0; i < shapes.size(); ++i) {
    const DenseShape& s = shapes[i];
    Operands& o = st->ops[i];
    o.x = RandomMatrix(s.m, s.k, seed++);
    o.y.resize(s.m, s.n);
    o.weights.resize(operands == CeilingOperands::kModel ? static_cast<size_t>(s.count) : 1);
    for (Weight& w : o.weights) {
      w.w = RandomMatrix(s.n, s.k, seed++);
      w.bias = RandomMatrix(1, s.n, seed++);
      w.wb.resize(static_cast<size_t>(s.n * s.k));
      nn::ops::ConvertToBf16(w.w.data(), s.n * s.k, w.wb.data());
      if (p == nn::ops::Precision::kBf16 && backend == nn::ops::GemmBackend::kOneDnn) {
        w.packed = nn::ops::PackedBf16Weight::Pack(w.wb.data(), s.n, s.k);
      }
    }
  }
  auto round = [st, p] {
    const auto t = Clock::now();
    for (size_t i = 0; i < st->shapes.size(); ++i) {
      const DenseShape& s = st->shapes[i];
      Operands& o = st->ops[i];
      for (int64_t r = 0; r < s.count; ++r) {
        const Weight& wt = o.weights[static_cast<size_t>(r) % o.weights.size()];
        const nn::ops::DenseWeight w{
            wt.w.data(), wt.wb.data(), s.n, s.k, wt.packed.empty() ? nullptr : &wt.packed, 0};
        nn::ops::Dense(o.x.data(), s.k, w, wt.bias.data(), false, p, o.y.data(), s.n, s.m, st->ws);
      }
    }
    return Since(t);
  };
  round();  // creates the primitives
  return round;
}

// Measurements whose rounds are interleaved (MeasureForwards): `iters` times, kRoundsInTurn
// rounds of every one in turn, so that the shared machine's noise falls on all of them alike;
// each keeps its best round. The rounds of one measurement come back to back (as the steps of a
// window do: the L3 cache, 32 MB here, then holds what the last one left, as in a sampler).
constexpr int kRoundsInTurn = 3;
struct Interleaved {
  std::function<double()> round;
  double best = 1e30;
};
void RunInterleaved(const std::vector<Interleaved*>& ms, int iters) {
  for (int it = 0; it < iters; ++it) {
    for (Interleaved* m : ms) {
      for (int r = 0; r < kRoundsInTurn; ++r) m->best = std::min(m->best, m->round());
    }
  }
}

// The timestep of the forward benchmarks (mid-schedule; the cost does not depend on it).
constexpr int kBenchTimestep = 499;

// Process CPU seconds (all threads; spinning counts too).
double CpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// One step (uncond + cond at kBenchTimestep, prepared as the sampler does) of a network,
// after one untimed step that creates the primitives: returns a function that runs one more
// and returns its wall seconds per pass; *cpu_s keeps the least process CPU seconds per pass
// seen (on a shared machine the steadier of the two).
template <typename Net, typename RunPass>
std::function<double()> PassRounds(const Net& net, int64_t rows, int threads,
                                   nn::ops::GemmBackend backend, const RunPass& run_pass,
                                   double* cpu_s) {
  struct State {
    MatrixRM x, music, out;
    nn::MusicContext ctx;
    nn::DecoderScratch s;
  };
  const auto& c = net.config();
  auto st = std::make_shared<State>();
  st->x = RandomMatrix(rows, c.nfeats, 7);
  st->music = RandomMatrix(c.seq_len, c.cond_dim, 8);
  st->ctx = net.EncodeMusic(ConstMatrixMap(st->music.data(), c.seq_len, c.cond_dim));
  st->s = net.NewScratch(static_cast<int>(rows), threads, backend);
  net.PrepareSteps({kBenchTimestep}, {nullptr, &st->ctx}, st->s);  // as the sampler does
  st->out.resize(rows, c.nfeats);
  auto step = [st, rows, nfeats = c.nfeats, run_pass] {
    const ConstMatrixMap xv(st->x.data(), rows, nfeats);
    run_pass(xv, nullptr, st->s, MatrixMap(st->out.data(), rows, nfeats));
    run_pass(xv, &st->ctx, st->s, MatrixMap(st->out.data(), rows, nfeats));
  };
  step();  // creates the primitives
  *cpu_s = 1e30;
  return [step, cpu_s] {
    const auto t = Clock::now();
    const double cpu = CpuSeconds();
    step();
    *cpu_s = std::min(*cpu_s, (CpuSeconds() - cpu) / 2);
    return Since(t) / 2;
  };
}

// A synthetic 3-minute song: a 120 bpm click track over two detuned chords (onsets, beats
// and chroma all have something to find).
std::vector<float> SynthSong() {
  const int64_t n = static_cast<int64_t>(kSongSeconds * kSongRate);
  std::vector<float> y(static_cast<size_t>(n));
  const double beat = 0.5;  // s
  for (int64_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) / kSongRate;
    const double chord = std::fmod(t, 8.0) < 4.0 ? 220.0 : 196.0;
    double v = 0.15 * std::sin(2 * M_PI * chord * t) + 0.1 * std::sin(2 * M_PI * chord * 1.5 * t);
    const double since_beat = std::fmod(t, beat);
    v += 0.5 * std::exp(-since_beat * 40.0) * std::sin(2 * M_PI * 1000.0 * since_beat);
    y[static_cast<size_t>(i)] = static_cast<float>(v);
  }
  return y;
}

// The dance (+ one window on all threads) in this process; returns its JSON.
json RunDance(const std::string& bundle_path, int threads, nn::ops::Precision precision) {
  json j;
  const auto t_load = Clock::now();
  auto model = pipeline::LodgeModel::Load(bundle_path, precision);
  if (!model.ok()) return json{{"error", model.status().ToString()}};
  (*model)->bundle().model_hash();  // as a worker's READY does
  j["load_s"] = Since(t_load);
  const auto& cfg = (*model)->config();
  const MatrixRM features = RandomMatrix(kDanceFrames, cfg.local.cond_dim, 9);
  pipeline::GenerateOptions o;
  o.threads = threads;
  const auto t = Clock::now();
  auto r = pipeline::Generate(**model, features.data(), kDanceFrames, cfg.local.cond_dim, o);
  if (!r.ok()) return json{{"error", r.status().ToString()}};
  j["dance_s"] = Since(t);
  j["global_s"] = r->global_seconds;
  j["local_s"] = r->local_seconds;
  j["local_windows"] = r->plan.local_num;
  j["steps"] = o.local_sampler.steps;
  // One window with every thread inside it.
  auto w = pipeline::RunSegments(**model, {r->jobs.front()}, threads, nullptr);
  if (!w.ok()) return json{{"error", w.status().ToString()}};
  j["window_s"] = w->front().seconds;
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  j["peak_rss_mib"] = static_cast<double>(ru.ru_maxrss) / 1024.0;
  return j;
}

// Runs RunDance in a child process (its own peak RSS); the JSON comes back through a pipe.
StatusOr<json> RunDanceInChild(const std::string& bundle_path, int threads,
                               nn::ops::Precision precision) {
  int fds[2];
  if (pipe(fds) != 0) return InternalError("lodge bench: pipe failed");
  std::fflush(nullptr);
  const pid_t pid = fork();
  if (pid < 0) return InternalError("lodge bench: fork failed");
  if (pid == 0) {
    close(fds[0]);
    std::string out;
    try {
      out = RunDance(bundle_path, threads, precision).dump();
    } catch (const std::exception& e) {
      out = json{{"error", std::string("exception: ") + e.what()}}.dump();
    }
    size_t done = 0;
    while (done < out.size()) {
      const ssize_t n = write(fds[1], out.data() + done, out.size() - done);
      if (n <= 0) break;
      done += static_cast<size_t>(n);
    }
    close(fds[1]);
    _exit(0);
  }
  close(fds[1]);
  std::string text;
  char buf[4096];
  for (;;) {
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n <= 0) break;
    text.append(buf, static_cast<size_t>(n));
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || text.empty()) {
    return InternalError("lodge bench: the dance process failed (status " + std::to_string(status) +
                         ")");
  }
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return InternalError("lodge bench: unreadable result of the dance");
  if (j.contains("error"))
    return InternalError("lodge bench: dance: " + j["error"].get<std::string>());
  return j;
}

// The GEMM ceilings and the two forwards (see the header) at one precision.
StatusOr<json> MeasureForwards(const std::string& bundle_path, int threads,
                               nn::ops::Precision precision, nn::ops::GemmBackend backend,
                               const BenchFlags& f) {
  json j;
  LODGE_ASSIGN_OR_RETURN(std::shared_ptr<const pipeline::LodgeModel> model,
                         pipeline::LodgeModel::Load(bundle_path, precision));
  const auto& cfg = model->config();
  const int64_t local_rows = cfg.pipeline.local_window;
  const int64_t global_rows = cfg.pipeline.global_sample_len;
  const auto local_shapes = DenseShapes(cfg.local, local_rows, true);
  const auto global_shapes = DenseShapes(cfg.global, global_rows, false);
  // Every measurement's rounds interleaved (RunInterleaved), so that each share compares a
  // forward and a ceiling measured over the same stretch of time.
  Interleaved ceiling{
      CeilingRounds(local_shapes, threads, precision, backend, CeilingOperands::kModel)};
  Interleaved hot{CeilingRounds(local_shapes, threads, precision, backend, CeilingOperands::kHot)};
  Interleaved global_ceiling{
      CeilingRounds(global_shapes, threads, precision, backend, CeilingOperands::kModel)};
  static const std::vector<float> z(static_cast<size_t>(cfg.local.style_dim), 0.5f);
  double local_cpu = 0, global_cpu = 0;
  Interleaved local{PassRounds(
      model->local_net(), local_rows, threads, backend,
      [model](ConstMatrixMap x, const nn::MusicContext* ctx, nn::DecoderScratch& s, MatrixMap out) {
        model->local_net().Forward(x, kBenchTimestep, ctx, 0, z.data(), s, out);
      },
      &local_cpu)};
  Interleaved global{PassRounds(
      model->global_net(), global_rows, threads, backend,
      [model](ConstMatrixMap x, const nn::MusicContext* ctx, nn::DecoderScratch& s, MatrixMap out) {
        model->global_net().Forward(x, kBenchTimestep, ctx, s, out);
      },
      &global_cpu)};
  RunInterleaved({&ceiling, &hot, &global_ceiling, &local, &global}, f.iters);
  const double ceiling_gflops = DenseFlops(local_shapes) / ceiling.best / 1e9;
  const double hot_ceiling = DenseFlops(local_shapes) / hot.best / 1e9;
  j["gemm_ceiling_gflops"] = ceiling_gflops;
  j["gemm_ceiling_hot_gflops"] = hot_ceiling;
  j["global_gemm_ceiling_gflops"] = DenseFlops(global_shapes) / global_ceiling.best / 1e9;
  const double local_s = local.best, global_s = global.best;
  const double local_gflop = StepPassFlops(cfg.local, local_rows, true) / 1e9;
  const double global_gflop = StepPassFlops(cfg.global, global_rows, false) / 1e9;
  j["local_forward"] = {{"rows", local_rows},
                        {"ms", local_s * 1e3},
                        {"cpu_ms", local_cpu * 1e3},
                        {"gflop", local_gflop},
                        {"gflops", local_gflop / local_s},
                        {"share_of_ceiling", local_gflop / local_s / ceiling_gflops},
                        {"share_of_hot_ceiling", local_gflop / local_s / hot_ceiling}};
  j["global_forward"] = {{"rows", global_rows},
                         {"ms", global_s * 1e3},
                         {"cpu_ms", global_cpu * 1e3},
                         {"gflop", global_gflop},
                         {"gflops", global_gflop / global_s},
                         {"share_of_ceiling",
                          global_gflop / global_s / j["global_gemm_ceiling_gflops"].get<double>()}};

  return j;
}

// issue 10's targets (the "must show" list), in seconds of one 1024-frame dance.
constexpr double kTargetFp32TwoCoresS = 22.0;
constexpr double kTargetBf16TwoCoresS = 12.0;
constexpr double kTargetBf16OneCoreS = 24.0;  // faster than real time (34.1 s of dance)
constexpr double kTargetForwardShare = 0.8;
constexpr double kTargetRssOverBundle = 1.5;

StatusOr<json> MustShow(const std::string& bundle_path, double bundle_mib, int threads,
                        nn::ops::GemmBackend backend, const BenchFlags& f) {
  json m;
  double worst_rss = 0;
  struct Run {
    nn::ops::Precision precision;
    int threads;
    const char* name;
    double target_s;  // 0: no target
  };
  const Run runs[] = {{nn::ops::Precision::kFp32, 2, "fp32_2_threads", kTargetFp32TwoCoresS},
                      {nn::ops::Precision::kBf16, 2, "bf16_2_threads", kTargetBf16TwoCoresS},
                      {nn::ops::Precision::kBf16, 1, "bf16_1_thread", kTargetBf16OneCoreS},
                      {nn::ops::Precision::kFp32, 1, "fp32_1_thread", 0.0}};
  for (const Run& r : runs) {  // every fork before the forwards below start threads
    LODGE_ASSIGN_OR_RETURN(json d, RunDanceInChild(bundle_path, r.threads, r.precision));
    const double dance_s = d["dance_s"].get<double>();
    m["dance_s"][r.name] = dance_s;
    if (r.target_s > 0) m["dance_target_s"][r.name] = r.target_s;
    worst_rss = std::max(worst_rss, d["peak_rss_mib"].get<double>() / bundle_mib);
  }
  for (const nn::ops::Precision p : {nn::ops::Precision::kFp32, nn::ops::Precision::kBf16}) {
    LODGE_ASSIGN_OR_RETURN(json fw, MeasureForwards(bundle_path, threads, p, backend, f));
    m["local_forward_share_of_ceiling"][nn::ops::PrecisionName(p)] =
        fw["local_forward"]["share_of_ceiling"];
    m["local_forward_share_of_hot_ceiling"][nn::ops::PrecisionName(p)] =
        fw["local_forward"]["share_of_hot_ceiling"];
  }
  m["local_forward_threads"] = threads;
  m["local_forward_share_target"] = kTargetForwardShare;
  m["peak_rss_over_bundle"] = worst_rss;
  m["peak_rss_over_bundle_target"] = kTargetRssOverBundle;
  return m;
}

// A temp dir removed at scope exit.
struct TempDir {
  std::string path;
  ~TempDir() {
    if (path.empty()) return;
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

Status RunBench(const BenchFlags& f) {
  if (f.threads < 0) return InvalidArgumentError("--threads must be >= 0 (0: all cores)");
  if (f.iters < 1) return InvalidArgumentError("--iters must be >= 1");
  const StatusOr<nn::ops::Precision> precision = nn::ops::ParsePrecision(f.precision);
  if (!precision.ok()) return precision.status().WithContext("--precision");
  const StatusOr<nn::ops::GemmBackend> backend = nn::ops::ParseGemmBackend(f.backend);
  if (!backend.ok()) return backend.status().WithContext("--backend");
  if (*precision == nn::ops::Precision::kBf16 && *backend != nn::ops::GemmBackend::kOneDnn) {
    return InvalidArgumentError("--precision bf16 needs --backend onednn");
  }
  const int threads = pipeline::ResolveThreads(f.threads);

  TempDir tmp;
  std::string bundle_path = f.model;
  if (bundle_path.empty()) {
    const char* base = std::getenv("TMPDIR");
    std::string dir = std::string(base != nullptr ? base : "/tmp") + "/lodge-bench-XXXXXX";
    if (mkdtemp(dir.data()) == nullptr) return InternalError("lodge bench: mkdtemp failed");
    tmp.path = dir;
    bundle_path = dir + "/random-full.safetensors";
    LODGE_RETURN_IF_ERROR(
        bundle::WriteRandomBundle(bundle_path, bundle::PresetConfig(bundle::Preset::kFull), 0));
  }
  const double bundle_mib =
      static_cast<double>(std::filesystem::file_size(bundle_path)) / (1024.0 * 1024.0);

  json j;
  j["threads"] = threads;
  j["precision"] = f.precision;
  j["backend"] = f.backend;
  j["gemm"] = nn::ops::GemmFingerprint(*precision, *backend);
  j["bundle_mib"] = bundle_mib;

  // The dance first, in a child forked while this process has no thread yet.
  if (!f.skip_dance) {
    LODGE_ASSIGN_OR_RETURN(json d, RunDanceInChild(bundle_path, threads, *precision));
    const double dance_s = d["dance_s"].get<double>();
    const double song_s = kDanceFrames / kFps;
    d["song_s"] = song_s;
    d["real_time_factor"] = song_s / dance_s;
    d["dances_per_core_hour"] = 3600.0 / (dance_s * threads);
    d["peak_rss_over_bundle"] = d["peak_rss_mib"].get<double>() / bundle_mib;
    j["dance"] = d;
  }

  if (f.must_show) {  // its dances fork too: before this process starts a thread
    LODGE_ASSIGN_OR_RETURN(j["must_show"], MustShow(bundle_path, bundle_mib, threads, *backend, f));
  }
  LODGE_ASSIGN_OR_RETURN(json fw, MeasureForwards(bundle_path, threads, *precision, *backend, f));
  j.update(fw);
  const double ceiling = j["gemm_ceiling_gflops"].get<double>();

  {  // Music features of a 3-minute song.
    const std::vector<float> song = SynthSong();
    features::MusicFeatureOptions fo;
    fo.num_threads = std::max(1, std::min(threads, 2));  // the features use at most 2
    fo.aist_name_rule = false;
    const auto t = Clock::now();
    auto mf = features::ComputeMusicFeaturesFromSamples(song, kSongRate, "bench-song.wav", fo);
    if (!mf.ok()) return mf.status().WithContext("lodge bench: features");
    j["features"] = {{"song_s", kSongSeconds}, {"s", Since(t)}, {"frames", mf->num_frames()}};
  }

  if (f.json) {
    std::printf("%s\n", j.dump(2).c_str());
    return OkStatus();
  }
  std::printf("lodge bench: %d threads, %s, %s, bundle %.0f MiB\n\n", threads, f.precision.c_str(),
              j["gemm"].get<std::string>().c_str(), bundle_mib);
  std::printf("| test | time | GFLOP/s | share of ceiling / notes |\n|---|---|---|---|\n");
  std::printf(
      "| GEMM ceiling, local dense shapes | | %.1f | the library alone, each layer's own weights "
      "(one weight per shape, in cache: %.1f) |\n",
      ceiling, j["gemm_ceiling_hot_gflops"].get<double>());
  const json& lf = j["local_forward"];
  const json& gf = j["global_forward"];
  std::printf(
      "| local forward (%ld rows) | %.1f ms | %.1f | %.0f %% (%.0f %% of the in-cache one) |\n",
      lf["rows"].get<long>(), lf["ms"].get<double>(), lf["gflops"].get<double>(),
      100 * lf["share_of_ceiling"].get<double>(), 100 * lf["share_of_hot_ceiling"].get<double>());
  std::printf("| global forward (%ld rows) | %.1f ms | %.1f | %.0f %% of %.1f |\n",
              gf["rows"].get<long>(), gf["ms"].get<double>(), gf["gflops"].get<double>(),
              100 * gf["share_of_ceiling"].get<double>(),
              j["global_gemm_ceiling_gflops"].get<double>());
  if (j.contains("dance")) {
    const json& d = j["dance"];
    std::printf("| local window (%d steps) | %.2f s | | all %d threads on one window |\n",
                d["steps"].get<int>(), d["window_s"].get<double>(), threads);
    std::printf(
        "| dance, %d frames (%.1f s) | %.2f s | | real time x%.2f, %.1f dances/core-hour "
        "(global %.2f s, local %.2f s) |\n",
        kDanceFrames, d["song_s"].get<double>(), d["dance_s"].get<double>(),
        d["real_time_factor"].get<double>(), d["dances_per_core_hour"].get<double>(),
        d["global_s"].get<double>(), d["local_s"].get<double>());
    std::printf("| peak RSS (dance process) | %.0f MiB | | %.2fx the bundle |\n",
                d["peak_rss_mib"].get<double>(), d["peak_rss_over_bundle"].get<double>());
  }
  std::printf("| music features, 3-minute song | %.2f s | | |\n", j["features"]["s"].get<double>());
  if (j.contains("must_show")) {
    const json& m = j["must_show"];
    std::printf("\n| must show (issue 10) | measured | target |\n|---|---|---|\n");
    for (const auto& [name, v] : m["dance_s"].items()) {
      char target[32] = "";
      if (m["dance_target_s"].contains(name)) {
        std::snprintf(target, sizeof target, "<= %.0f s", m["dance_target_s"][name].get<double>());
      }
      std::printf("| dance, %s | %.2f s | %s |\n", name.c_str(), v.get<double>(), target);
    }
    for (const auto& [name, v] : m["local_forward_share_of_ceiling"].items()) {
      std::printf(
          "| local forward share of ceiling, %s, %d threads | %.0f %% (%.0f %% of the in-cache "
          "one) | >= %.0f %% |\n",
          name.c_str(), m["local_forward_threads"].get<int>(), 100 * v.get<double>(),
          100 * m["local_forward_share_of_hot_ceiling"][name].get<double>(),
          100 * m["local_forward_share_target"].get<double>());
    }
    std::printf("| peak RSS / bundle (largest) | %.2fx | <= %.1fx |\n",
                m["peak_rss_over_bundle"].get<double>(),
                m["peak_rss_over_bundle_target"].get<double>());
  }
  return OkStatus();
}

}  // namespace

void RegisterBenchCommand(CLI::App& app) {
  auto f = std::make_shared<BenchFlags>();
  CLI::App* cmd = app.add_subcommand("bench", "measure GEMM ceiling, forwards, a dance, features");
  cmd->group(kCommandsLocal);
  cmd->add_option("-m,--model", f->model, "model bundle (default: a random full-size bundle)")
      ->group(kGroupModel);
  cmd->add_option("--threads", f->threads, "cores to use (0: all)")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber)
      ->group(kGroupModel);
  AddPrecisionFlag(cmd, &f->precision);
  cmd->add_option("--backend", f->backend, "GEMM library of the ceiling and forwards")
      ->capture_default_str()
      ->check(CLI::IsMember({"onednn", "eigen"}))
      ->group(kGroupModel);
  cmd->add_flag("--json", f->json, "print one JSON object instead of the table")
      ->group(kGroupOutputs);
  cmd->add_flag("--skip-dance", f->skip_dance, "skip the window, the dance and the RSS")
      ->group(kGroupAnalysis);
  cmd->add_flag("--must-show", f->must_show,
                "also the dance at fp32/bf16 on 1 and 2 threads and both forwards' shares "
                "(issue 10's targets; about 4 dances more)")
      ->group(kGroupAnalysis);
  cmd->add_option("--iters", f->iters, "timed repetitions (best of)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber)
      ->group(kGroupAnalysis);
  cmd->callback([f] {
    const Status s = RunBench(*f);
    if (!s.ok()) Fail("bench", s);
  });
}

}  // namespace lodge::cli
