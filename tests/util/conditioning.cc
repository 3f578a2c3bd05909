#include "tests/util/conditioning.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace lodge::testing {

std::vector<std::vector<float>> CornerPerturbations(const std::vector<float>& x, double delta) {
  EXPECT_EQ(x.size() % kRowWidth, 0u) << "not rows of " << kRowWidth;
  std::vector<std::vector<float>> p(kPatterns, x);
  for (int k = 0; k < kPatterns; ++k) {
    for (size_t i = 0; i < x.size(); ++i) {
      const int c = static_cast<int>(i % kRowWidth);
      const int bit = c < kFirstBlock ? c % kBlock : (c - kFirstBlock) % kBlock;
      p[k][i] = static_cast<float>(x[i] + (((k >> bit) & 1) ? delta : -delta));
    }
  }
  return p;
}

std::vector<double> Response(const std::vector<float>& at,
                             const std::vector<std::vector<float>>& images) {
  std::vector<double> r(at.size(), 0.0);
  for (const auto& m : images) {
    EXPECT_EQ(m.size(), at.size());
    for (size_t i = 0; i < std::min(at.size(), m.size()); ++i)
      r[i] = std::max(r[i], std::fabs(static_cast<double>(m[i]) - at[i]));
  }
  return r;
}

std::vector<double> Sensitivity(const std::function<std::vector<float>(std::vector<float>)>& f,
                                const std::vector<float>& x, double delta) {
  std::vector<std::vector<float>> images;
  for (auto& p : CornerPerturbations(x, delta)) images.push_back(f(std::move(p)));
  return Response(f(x), images);
}

void ExpectConditionedClose(const std::string& what, const float* actual, const float* want,
                            int64_t n, const std::vector<double>& sensitivity, double tol) {
  ASSERT_EQ(static_cast<int64_t>(sensitivity.size()), n) << what;
  int64_t sensitive = 0, worst = -1, worst_well = -1;
  double excess = -1, well_err = 0, max_err = 0, max_s = 0;
  for (int64_t i = 0; i < n; ++i) {
    const double e = std::fabs(static_cast<double>(actual[i]) - want[i]);
    max_err = std::max(max_err, e);
    max_s = std::max(max_s, sensitivity[i]);
    if (sensitivity[i] * kMargin > tol) ++sensitive;
    if (sensitivity[i] <= kWellConditioned && e > well_err) well_err = e, worst_well = i;
    const double over = e - (tol + kMargin * sensitivity[i]);
    if (over > excess) excess = over, worst = i;
  }
  std::printf(
      "[ observed ] %s: max |err| = %.3g; %.3g where the reference is well-conditioned "
      "(sensitivity "
      "<= %.0e); %lld of %lld elements more sensitive than %.0e allows (sensitivity up to %.3g)\n",
      what.c_str(), max_err, well_err, kWellConditioned, static_cast<long long>(sensitive),
      static_cast<long long>(n), tol, max_s);
  EXPECT_LE(excess, 0.0) << what << ": element " << worst << " is " << actual[worst] << ", golden "
                         << want[worst] << ", sensitivity " << sensitivity[worst];
  if (worst_well >= 0) {
    EXPECT_LE(well_err, tol) << what << ": well-conditioned element " << worst_well;
  }
}

}  // namespace lodge::testing
