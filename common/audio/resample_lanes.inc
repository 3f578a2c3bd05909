// The lane kernels of resample.cc, compiled once per SIMD level (common/base/simd.h): included
// by resample.cc inside a namespace per level, after the types and scalar kernels they use.
// NOLINT(build/header_guard): included several times on purpose.

// One super-block starting at output `base` (8 * lock.span outputs). `xt` is scratch.
void RunSuperBlock(const Kernel& k, const double* tr, int64_t base, const PhaseLock& lock,
                   std::vector<float>& xt, float* y) {
  const int64_t S = lock.span, D = lock.in_step, st = k.index_step;
  const int64_t max_taps = k.nwin / st + 2;
  // Lane-interleaved inputs: xt[m * 8 + l] = x[lo + l * D + m] (0 outside the signal).
  const int64_t n_first = static_cast<int64_t>(tr[base]);
  const int64_t n_last = static_cast<int64_t>(tr[base + S - 1]);
  const int64_t lo = n_first - max_taps;
  const int64_t rows = (n_last - n_first) + 2 * max_taps + 2;
  xt.resize(static_cast<size_t>(rows * kLanes));
  for (int l = 0; l < kLanes; ++l) {
    const int64_t start = lo + l * D;
    for (int64_t m = 0; m < rows; ++m) {
      const int64_t src = start + m;
      xt[m * kLanes + l] = (src >= 0 && src < k.n_orig) ? k.x[src] : 0.0f;
    }
  }
  // A locked step: its shared taps, per-lane etas and its accumulator.
  struct Step {
    int64_t j;
    Taps p;  // lane 0's (shared offsets / counts)
    V8d eta_l, eta_r;
    V8f acc;
    int64_t m0;
  };
  const double* wd = k.wd;
  auto left = [&](Step& s, int64_t i) {
    const int64_t idx = s.p.off_l + i * st;
    V8f xv;
    __builtin_memcpy(&xv, &xt[(s.m0 - i) * kLanes], sizeof xv);
    const V8d weight = wd[2 * idx] + s.eta_l * wd[2 * idx + 1];
    s.acc = __builtin_convertvector(
        __builtin_convertvector(s.acc, V8d) + weight * __builtin_convertvector(xv, V8d), V8f);
  };
  auto right = [&](Step& s, int64_t i) {
    const int64_t idx = s.p.off_r + i * st;
    V8f xv;
    __builtin_memcpy(&xv, &xt[(s.m0 + i + 1) * kLanes], sizeof xv);
    const V8d weight = wd[2 * idx] + s.eta_r * wd[2 * idx + 1];
    s.acc = __builtin_convertvector(
        __builtin_convertvector(s.acc, V8d) + weight * __builtin_convertvector(xv, V8d), V8f);
  };
  // Runs up to kGroup locked steps interleaved (independent accumulators hide the latency of
  // the float32 round trip); each step's taps stay in order: left wing, then right wing.
  constexpr int kGroup = 4;
  Step group[kGroup];
  int n_group = 0;
  auto flush = [&] {
    int64_t common_l = INT64_MAX, common_r = INT64_MAX;
    for (int g = 0; g < n_group; ++g) {
      common_l = std::min(common_l, group[g].p.count_l);
      common_r = std::min(common_r, group[g].p.count_r);
    }
    for (int64_t i = 0; i < common_l; ++i)
      for (int g = 0; g < n_group; ++g) left(group[g], i);
    for (int g = 0; g < n_group; ++g)
      for (int64_t i = common_l; i < group[g].p.count_l; ++i) left(group[g], i);
    for (int64_t i = 0; i < common_r; ++i)
      for (int g = 0; g < n_group; ++g) right(group[g], i);
    for (int g = 0; g < n_group; ++g) {
      for (int64_t i = common_r; i < group[g].p.count_r; ++i) right(group[g], i);
      for (int l = 0; l < kLanes; ++l) y[base + l * S + group[g].j] = group[g].acc[l];
    }
    n_group = 0;
  };
  for (int64_t j = 0; j < S; ++j) {
    Taps p[kLanes];
    bool locked = true;
    for (int l = 0; l < kLanes; ++l) {
      p[l] = TapsAt(k, tr[base + l * S + j]);
      if (l > 0 &&
          (p[l].off_l != p[0].off_l || p[l].off_r != p[0].off_r || p[l].count_l != p[0].count_l ||
           p[l].count_r != p[0].count_r || p[l].n - l * D != p[0].n)) {
        locked = false;
      }
    }
    const int64_t m0 = p[0].n - lo;
    if (!locked || m0 - p[0].count_l + 1 < 0 || m0 + p[0].count_r >= rows) {
      for (int l = 0; l < kLanes; ++l) RunOne(k, tr[base + l * S + j], y + base + l * S + j);
      continue;
    }
    Step& s = group[n_group++];
    s.j = j;
    s.p = p[0];
    s.m0 = m0;
    for (int l = 0; l < kLanes; ++l) {
      s.eta_l[l] = p[l].eta_l;
      s.eta_r[l] = p[l].eta_r;
      s.acc[l] = 0.0f;
    }
    if (n_group == kGroup) flush();
  }
  if (n_group > 0) flush();
}

// One super-block of 8 * span outputs from `base` (base and span multiples of p). `xd` is
// scratch (capacity reserved by the caller).
void RunExactSuperBlock(const Kernel& k, const PhaseTable& pt, int64_t base, int64_t span,
                        double* xd, float* y) {
  const int64_t p = pt.p, q = pt.q;
  const int64_t lane_in = span / p * q;  // input offset between lanes
  auto n_of = [&](int64_t t) { return pt.n0[t % p] + (t / p) * q; };
  const int64_t n_first = n_of(base), n_last = n_of(base + span - 1);
  const int64_t lo = n_first - pt.max_l;
  const int64_t rows = n_last - n_first + pt.max_l + pt.max_r + 2;
  for (int64_t m = 0; m < rows; ++m) {
    for (int l = 0; l < kLanes; ++l) {
      const int64_t src = lo + l * lane_in + m;
      xd[m * kLanes + l] = (src >= 0 && src < k.n_orig) ? static_cast<double>(k.x[src]) : 0.0;
    }
  }
  const double* xb = xd;
  struct Chain {
    int64_t j;
    const double* x;  // row of the output's input index n
    const double* wl;
    const double* wr;
    int32_t nl, nr;
  };
  Chain c[kExactChains];
  int nc = 0;
  auto flush = [&] {
    // float64 product, float64 add, round to float32 (8 lanes; one zmm register per value in
    // the AVX-512 copy, two halves in the AVX2 one).
    V8f acc[kExactChains];
    for (int g = 0; g < nc; ++g) acc[g] = V8f{};
    auto tap = [&](int g, double w, const double* xrow) {
      V8d xv;
      __builtin_memcpy(&xv, xrow, sizeof xv);
      acc[g] = __builtin_convertvector(__builtin_convertvector(acc[g], V8d) + w * xv, V8f);
    };
    int32_t common_l = INT32_MAX, common_r = INT32_MAX;
    for (int g = 0; g < nc; ++g) {
      common_l = std::min(common_l, c[g].nl);
      common_r = std::min(common_r, c[g].nr);
    }
    if (nc == kExactChains) {
      for (int32_t i = 0; i < common_l; ++i) {
        for (int g = 0; g < kExactChains; ++g) tap(g, c[g].wl[i], c[g].x - i * kLanes);
      }
    } else {
      for (int32_t i = 0; i < common_l; ++i) {
        for (int g = 0; g < nc; ++g) tap(g, c[g].wl[i], c[g].x - i * kLanes);
      }
    }
    for (int g = 0; g < nc; ++g) {
      for (int32_t i = common_l; i < c[g].nl; ++i) tap(g, c[g].wl[i], c[g].x - i * kLanes);
    }
    if (nc == kExactChains) {
      for (int32_t i = 0; i < common_r; ++i) {
        for (int g = 0; g < kExactChains; ++g) tap(g, c[g].wr[i], c[g].x + (i + 1) * kLanes);
      }
    } else {
      for (int32_t i = 0; i < common_r; ++i) {
        for (int g = 0; g < nc; ++g) tap(g, c[g].wr[i], c[g].x + (i + 1) * kLanes);
      }
    }
    for (int g = 0; g < nc; ++g) {
      for (int32_t i = common_r; i < c[g].nr; ++i) tap(g, c[g].wr[i], c[g].x + (i + 1) * kLanes);
      for (int l = 0; l < kLanes; ++l) y[base + l * span + c[g].j] = acc[g][l];
    }
    nc = 0;
  };
  for (int64_t j = 0; j < span; ++j) {
    const int64_t ph = j % p;  // base is a multiple of p
    const int64_t n = n_of(base + j);
    const bool interior =
        n + 1 >= pt.count_l[ph] && k.n_orig - (n + (kLanes - 1) * lane_in) - 1 >= pt.count_r[ph];
    if (!interior) {
      for (int l = 0; l < kLanes; ++l) {
        const int64_t t = base + l * span + j;
        ExactOne(pt, k.x, k.n_orig, t, y + t);
      }
      continue;
    }
    Chain& ch = c[nc++];
    ch.j = j;
    ch.x = xb + (n - lo) * kLanes;
    ch.wl = pt.wl.data() + ph * pt.max_l;
    ch.wr = pt.wr.data() + ph * pt.max_r;
    ch.nl = pt.count_l[ph];
    ch.nr = pt.count_r[ph];
    if (nc == kExactChains) flush();
  }
  if (nc > 0) flush();
}
