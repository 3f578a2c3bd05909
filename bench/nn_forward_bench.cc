// Benchmark: forward time of one full-size LODGE local window (256 frames: the unconditional and
// the conditional Forward of one DDIM step, music encoded once per window as in sampling) next to
// a plain Eigen GEMM of the same FLOP count, printed as a ratio. Also: the global window
// (104 frames), the per-window music encoding, and minor page faults per step.
//
//   nn_forward_bench [--bundle <full.safetensors>] [--iters N]
// Without --bundle a random full-size bundle (bundle::WriteRandomBundle, the same as
// `lodge convert --random --preset full`) is written to $TMPDIR (or /tmp) and removed at exit.
// Single-threaded (Eigen is built without OpenMP here; parallelism is over windows).
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "common/base/tensor.h"
#include "common/bundle/bundle.h"
#include "common/bundle/config.h"
#include "common/convert/random_bundle.h"
#include "common/nn/models/global_decoder.h"
#include "common/nn/models/local_decoder.h"

namespace {

using Clock = std::chrono::steady_clock;
using lodge::MatrixRM;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

long MinorFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

MatrixRM Random(int rows, int cols, uint32_t seed, float scale) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-scale, scale);
  MatrixRM m(rows, cols);
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = u(rng);
  return m;
}

// FLOPs (2 per multiply-add) of one Forward pass as implemented (step-invariant music K/V
// excluded: they are cached per window). rows L, memory Lc + tail.
double ForwardFlops(const lodge::bundle::NetworkConfig& c, int rows, bool local) {
  const double L = rows, D = c.latent_dim, F = c.ff_size, nf = c.nfeats;
  const double tail = local ? 3 : 2;
  const double lm = c.seq_len + tail;
  double f = 2 * L * nf * D;                          // input_projection
  f += 2 * (D * 4 * D + 4 * D * D + 4 * D * 2 * D);   // time MLP, t_vec, time tokens
  if (local) f += 2 * (c.style_dim * D + 3 * D * D);  // MappingNet shared + head
  double layer = 0;
  layer += 3 * 2 * D * 2 * D;                     // 3 FiLM mat-vecs
  layer += 2 * L * D * 2 * D + 2 * L * D * D;     // self-attn Q|K, V
  layer += 2 * 2 * L * L * D;                     // scores + P V
  layer += 2 * L * D * D;                         // out_proj
  layer += 2 * L * D * D + 2 * 2 * tail * D * D;  // cross Q, tail K/V
  layer += 2 * 2 * L * lm * D;                    // cross scores + P V
  layer += 2 * L * D * D;                         // out_proj
  layer += 2 * 2 * L * D * F;                     // feed-forward
  f += c.num_layers * layer;
  f += 2 * L * D * nf;                 // final_layer
  if (local) f += 2 * 2 * L * nf * D;  // refine tail
  return f;
}

// The FLOPs a step's cond pass takes from its uncond pass (same x_t; nn/models/decoder_core.h):
// input_projection and layer 0's self-attention sublayer. A step performs 2 passes less this.
double SharedPrefixFlops(const lodge::bundle::NetworkConfig& c, int rows) {
  const double L = rows, D = c.latent_dim;
  return 2 * L * c.nfeats * D + 2 * L * D * 2 * D + 2 * L * D * D * 2 + 2 * 2 * L * L * D;
}

double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

// Median thread-CPU seconds of `fn` over iters runs (after one warm-up). CPU time rather than
// wall time because the machine is shared: other processes' load then inflates the result
// less (cache and memory-bandwidth contention still count). The median wall time is printed
// alongside by the callers via *wall.
template <typename Fn>
double Median(int iters, Fn&& fn, double* wall = nullptr) {
  fn();
  std::vector<double> t, w;
  for (int i = 0; i < iters; ++i) {
    const auto a = Clock::now();
    const double c = ThreadCpuSeconds();
    fn();
    t.push_back(ThreadCpuSeconds() - c);
    w.push_back(Seconds(a, Clock::now()));
  }
  std::sort(t.begin(), t.end());
  std::sort(w.begin(), w.end());
  if (wall != nullptr) *wall = w[w.size() / 2];
  return t[t.size() / 2];
}

// A plain Eigen GEMM (M=256, K=512, N chosen) with the same FLOP count.
double GemmSeconds(double flops, int iters) {
  const int m = 256, k = 512;
  const int n = std::max(1, static_cast<int>(flops / (2.0 * m * k) + 0.5));
  const MatrixRM a = Random(m, k, 11, 1.0f);
  const MatrixRM b = Random(k, n, 12, 1.0f);
  MatrixRM c(m, n);
  double wall = 0;
  const double s = Median(
      iters, [&] { c.noalias() = a * b; }, &wall);
  std::printf(
      "  plain Eigen GEMM (%d x %d) * (%d x %d): %.2f GFLOP, %.1f ms CPU (%.1f ms wall), "
      "%.1f GFLOP/s\n",
      m, k, k, n, 2.0 * m * n * k / 1e9, s * 1e3, wall * 1e3, 2.0 * m * n * k / s / 1e9);
  return s * flops / (2.0 * m * n * k);
}

}  // namespace

int main(int argc, char** argv) {
  std::string path;
  int iters = 5;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--bundle") && i + 1 < argc) {
      path = argv[++i];
    } else if (!std::strcmp(argv[i], "--iters") && i + 1 < argc) {
      iters = std::max(1, std::atoi(argv[++i]));
    } else {
      std::fprintf(stderr, "usage: %s [--bundle <full.safetensors>] [--iters N]\n", argv[0]);
      return 2;
    }
  }
  std::string temp;
  if (path.empty()) {
    const char* dir = std::getenv("TMPDIR");
    temp = std::string(dir ? dir : "/tmp") + "/lodge_nn_bench_full_" +
           std::to_string(static_cast<long>(getpid())) + ".safetensors";
    const auto a = Clock::now();
    lodge::Status st = lodge::bundle::WriteRandomBundle(
        temp, lodge::bundle::PresetConfig(lodge::bundle::Preset::kFull), 1);
    if (!st.ok()) {
      std::fprintf(stderr, "writing %s: %s\n", temp.c_str(), st.ToString().c_str());
      return 1;
    }
    std::printf("wrote random full bundle %s in %.1f s\n", temp.c_str(), Seconds(a, Clock::now()));
    path = temp;
  }
  auto cleanup = [&] {
    if (!temp.empty()) std::filesystem::remove(temp);
  };
  auto bundle = lodge::bundle::Bundle::Open(path);
  if (!bundle.ok()) {
    std::fprintf(stderr, "%s\n", bundle.status().ToString().c_str());
    cleanup();
    return 1;
  }
  auto local = lodge::nn::LocalDecoder::Load(*bundle);
  auto global = lodge::nn::GlobalDecoder::Load(*bundle);
  if (!local.ok() || !global.ok()) {
    std::fprintf(stderr, "load: %s %s\n", local.status().ToString().c_str(),
                 global.status().ToString().c_str());
    cleanup();
    return 1;
  }
  std::printf("Eigen %d.%d.%d, SIMD %s, 1 thread, %d timed iterations (median)\n",
              EIGEN_WORLD_VERSION, EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION,
              Eigen::SimdInstructionSetsInUse(), iters);

  {  // Local window: 256 frames, cond + uncond at t = 499.
    const lodge::nn::LocalDecoder& net = **local;
    const auto& c = net.config();
    const int rows = c.seq_len;
    const MatrixRM x = Random(rows, c.nfeats, 1, 1.0f);
    const MatrixRM music = Random(c.seq_len, c.cond_dim, 2, 1.0f);
    const MatrixRM z = Random(2, c.style_dim, 3, 1.0f);
    lodge::nn::DecoderScratch scratch = net.NewScratch(rows);
    MatrixRM unc(rows, c.nfeats), cond(rows, c.nfeats);
    lodge::nn::MusicContext ctx;
    const double enc = Median(iters, [&] {
      ctx = net.EncodeMusic(lodge::ConstMatrixMap(music.data(), music.rows(), music.cols()));
    });
    net.PrepareSteps({499}, {nullptr, &ctx}, scratch);  // as the sampler does per window
    const lodge::ConstMatrixMap xv(x.data(), rows, c.nfeats);
    auto step = [&] {
      net.Forward(xv, 499, nullptr, 3, z.data(), scratch,
                  lodge::MatrixMap(unc.data(), rows, c.nfeats));
      net.Forward(xv, 499, &ctx, 3, z.data() + c.style_dim, scratch,
                  lodge::MatrixMap(cond.data(), rows, c.nfeats));
    };
    step();  // warm-up: first touch of the scratch, packing workspace growth
    const long faults0 = MinorFaults();
    double wall = 0;
    const double s = Median(iters, step, &wall);
    const long faults = MinorFaults() - faults0;
    const double flops = 2 * ForwardFlops(c, rows, true) - SharedPrefixFlops(c, rows);
    std::printf(
        "local window (256 frames, uncond + cond): %.1f ms CPU (%.1f ms wall) per step, "
        "%.2f GFLOP, %.1f GFLOP/s; minor page faults over %d steps: %ld\n",
        s * 1e3, wall * 1e3, flops / 1e9, flops / s / 1e9, iters + 1, faults);
    std::printf("  music encoding (once per window): %.1f ms\n", enc * 1e3);
    const double gemm = GemmSeconds(flops, iters);
    std::printf("  ratio forward / same-FLOP GEMM: %.2f\n", s / gemm);
  }
  {  // Global window: 104 frames against 1026 memory tokens.
    const lodge::nn::GlobalDecoder& net = **global;
    const auto& c = net.config();
    const int rows = 104;
    const MatrixRM x = Random(rows, c.nfeats, 4, 1.0f);
    const MatrixRM music = Random(c.seq_len, c.cond_dim, 5, 1.0f);
    lodge::nn::DecoderScratch scratch = net.NewScratch(rows);
    MatrixRM unc(rows, c.nfeats), cond(rows, c.nfeats);
    lodge::nn::MusicContext ctx;
    const double enc = Median(iters, [&] {
      ctx = net.EncodeMusic(lodge::ConstMatrixMap(music.data(), music.rows(), music.cols()));
    });
    net.PrepareSteps({499}, {nullptr, &ctx}, scratch);  // as the sampler does per window
    const lodge::ConstMatrixMap xv(x.data(), rows, c.nfeats);
    auto step = [&] {
      net.Forward(xv, 499, nullptr, scratch, lodge::MatrixMap(unc.data(), rows, c.nfeats));
      net.Forward(xv, 499, &ctx, scratch, lodge::MatrixMap(cond.data(), rows, c.nfeats));
    };
    double wall = 0;
    const double s = Median(iters, step, &wall);
    const double flops = 2 * ForwardFlops(c, rows, false) - SharedPrefixFlops(c, rows);
    std::printf(
        "global window (104 frames, uncond + cond): %.1f ms CPU (%.1f ms wall) per step, "
        "%.2f GFLOP, %.1f GFLOP/s\n",
        s * 1e3, wall * 1e3, flops / 1e9, flops / s / 1e9);
    std::printf("  music encoding (once per window): %.1f ms\n", enc * 1e3);
    const double gemm = GemmSeconds(flops, iters);
    std::printf("  ratio forward / same-FLOP GEMM: %.2f\n", s / gemm);
  }
  cleanup();
  return 0;
}
