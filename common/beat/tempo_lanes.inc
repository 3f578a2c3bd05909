// The lane kernel of tempo.cc, compiled once per SIMD level (common/base/simd.h): included by
// tempo.cc inside a namespace per level.
// NOLINT(build/header_guard): included several times on purpose.

// ac[k] = sum_i a[i] * a[i + k] for k < win, per lane (a: win rows of kLanes frames).
void LaneAutocorrelation(const V8dU* a, int win, V8dU* ac) {
  // Lags in blocks of kLagBlock sharing the loads of a[i]; each lag's products are summed
  // in order of i.
  constexpr int kLagBlock = 8;
  for (int k0 = 0; k0 < win; k0 += kLagBlock) {
    const int kb = std::min(kLagBlock, win - k0);
    V8d acc[kLagBlock] = {};
    const int common = win - (k0 + kb - 1);  // every lag of the block has these i
    if (kb == kLagBlock) {
      for (int i = 0; i < common; ++i) {
        const V8d ai = a[i];
        const V8dU* b = a + i + k0;
        for (int j = 0; j < kLagBlock; ++j) acc[j] += ai * b[j];
      }
    } else {
      for (int i = 0; i < common; ++i) {
        for (int j = 0; j < kb; ++j) acc[j] += a[i] * a[i + k0 + j];
      }
    }
    for (int j = 0; j < kb; ++j) {
      for (int i = common; i < win - k0 - j; ++i) acc[j] += a[i] * a[i + k0 + j];
      ac[k0 + j] = acc[j];
    }
  }
}
