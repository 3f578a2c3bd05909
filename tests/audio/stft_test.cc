// STFT unit tests: numpy reflect padding, the scipy Hann window, frame count, and the values
// against a direct O(n^2) float64 DFT.
#include "common/audio/stft.h"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <vector>

#include "common/audio/fft.h"

namespace lodge::audio {
namespace {

TEST(Stft, ReflectPadMatchesNumpy) {
  // np.pad([1,2,3,4], 5, mode='reflect') = [2 3 4 3 2 | 1 2 3 4 | 3 2 1 2 3]
  const float y[4] = {1, 2, 3, 4};
  StftOptions o;
  o.n_fft = 10;
  const auto p = PadSignal(y, 4, o);
  const std::vector<float> want = {2, 3, 4, 3, 2, 1, 2, 3, 4, 3, 2, 1, 2, 3};
  EXPECT_EQ(p, want);
  // np.pad([1,2,3], 7, mode='reflect') = [2 3 2 1 2 3 2 | 1 2 3 | 2 1 2 3 2 1 2]
  const float z[3] = {1, 2, 3};
  o.n_fft = 14;
  const std::vector<float> want2 = {2, 3, 2, 1, 2, 3, 2, 1, 2, 3, 2, 1, 2, 3, 2, 1, 2};
  EXPECT_EQ(PadSignal(z, 3, o), want2);
  o.pad_mode = PadMode::kConstant;
  const std::vector<float> want3 = {0, 0, 0, 0, 0, 0, 0, 1, 2, 3, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_EQ(PadSignal(z, 3, o), want3);
}

TEST(Stft, PeriodicHann) {
  const auto w = GetWindow(WindowType::kHann, 8);
  ASSERT_EQ(w.size(), 8u);
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(w[i], 0.5 - 0.5 * std::cos(2 * M_PI * i / 8), 1e-15);
  EXPECT_EQ(w[0], 0.0);
  EXPECT_EQ(w[4], 1.0);
}

TEST(Stft, LinspaceEndsExactly) {
  const auto v = Linspace(-M_PI, M_PI, 2049);
  EXPECT_EQ(v.front(), -M_PI);
  EXPECT_EQ(v.back(), M_PI);
  EXPECT_EQ(v[1024], -M_PI + 1024 * (2 * M_PI / 2048));
}

TEST(Stft, MatchesDirectDft) {
  const int n = 3000;
  std::vector<float> y(n);
  for (int i = 0; i < n; ++i)
    y[i] = static_cast<float>(std::sin(0.05 * i) + 0.3 * std::cos(0.71 * i));
  StftOptions o;
  o.n_fft = 256;
  o.hop_length = 64;
  auto s = Stft(y.data(), n, o);
  ASSERT_TRUE(s.ok()) << s.status().ToString();
  EXPECT_EQ(s->rows(), 1 + n / 64);
  EXPECT_EQ(s->cols(), 129);
  const auto padded = PadSignal(y.data(), n, o);
  const auto w = GetWindow(WindowType::kHann, 256);
  for (int t : {0, 1, 20, static_cast<int>(s->rows()) - 1}) {
    for (int k : {0, 1, 17, 64, 128}) {
      std::complex<double> acc = 0;
      for (int m = 0; m < 256; ++m)
        acc += w[m] * static_cast<double>(padded[t * 64 + m]) *
               std::polar(1.0, -2 * M_PI * k * m / 256);
      EXPECT_NEAR((*s)(t, k).real(), acc.real(), 1e-4) << t << "," << k;
      EXPECT_NEAR((*s)(t, k).imag(), acc.imag(), 1e-4) << t << "," << k;
    }
  }
  auto p = PowerSpectrogram(y.data(), n, o);
  ASSERT_TRUE(p.ok());
  EXPECT_FLOAT_EQ((*p)(5, 3), std::norm((*s)(5, 3)));
}

TEST(Stft, TooShortWithoutCenterIsAnError) {
  std::vector<float> y(100, 0.f);
  StftOptions o;
  o.center = false;
  EXPECT_EQ(Stft(y.data(), 100, o).status().code(), StatusCode::kInvalidArgument);
  o.center = true;  // padded to 2148 >= 2048: one frame
  auto s = Stft(y.data(), 100, o);
  ASSERT_TRUE(s.ok());
  EXPECT_EQ(s->rows(), 1);
  EXPECT_EQ(Stft(y.data(), 0, o).status().code(), StatusCode::kInvalidArgument);
}

TEST(Fft, ComplexRoundTrip) {
  ComplexFft f(12);
  std::vector<std::complex<double>> x(12), X(12), back(12);
  for (int i = 0; i < 12; ++i) x[i] = {std::sin(i * 1.0), std::cos(i * 0.3)};
  f.Forward(x.data(), X.data());
  f.Inverse(X.data(), back.data());
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(std::abs(back[i] - x[i]), 0.0, 1e-12);
}

TEST(Fft, BatchMatchesDirectDftAndLanesAreIndependent) {
  for (int n : {4, 8, 128, 2048}) {
    RealFftBatch f(n);
    const int nb = f.num_bins();
    // Lane l holds frame l; frame 3 is repeated in lane 6 to check lane independence.
    auto sample = [](int frame, int i) {
      return std::sin(0.37 * i * (frame + 1) + frame) + 0.1 * frame;
    };
    for (int i = 0; i < n; ++i) {
      for (int l = 0; l < RealFftBatch::kLanes; ++l)
        f.input()[i * RealFftBatch::kLanes + l] = sample(l == 6 ? 3 : l, i);
    }
    std::vector<std::complex<double>> out(RealFftBatch::kLanes * nb);
    f.Forward(out.data());
    for (int l = 0; l < RealFftBatch::kLanes; l += (n > 128 ? 3 : 1)) {
      const int frame = l == 6 ? 3 : l;
      double scale = 0;
      for (int i = 0; i < n; ++i) scale += std::abs(sample(frame, i));
      for (int k = 0; k < nb; k += (n > 128 ? 41 : 1)) {  // a spread of bins at n = 2048
        std::complex<long double> acc = 0;
        for (int m = 0; m < n; ++m) {
          const long double a = -2.0L * 3.14159265358979323846264338327950288L * k * m / n;
          acc += static_cast<long double>(sample(frame, m)) *
                 std::complex<long double>(std::cos(a), std::sin(a));
        }
        EXPECT_NEAR(out[l * nb + k].real(), static_cast<double>(acc.real()), 1e-14 * scale)
            << n << " " << l << " " << k;
        EXPECT_NEAR(out[l * nb + k].imag(), static_cast<double>(acc.imag()), 1e-14 * scale)
            << n << " " << l << " " << k;
      }
    }
    for (int k = 0; k < nb; ++k) ASSERT_EQ(out[6 * nb + k], out[3 * nb + k]) << n << " " << k;
  }
}

}  // namespace
}  // namespace lodge::audio
