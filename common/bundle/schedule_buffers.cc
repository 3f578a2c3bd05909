#include "common/bundle/schedule_buffers.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/bundle/tensor_names.h"

namespace lodge::bundle {
namespace {

constexpr double kCosineS = 8e-3;                // make_beta_schedule cosine_s (spec §2.5)
constexpr double kMaxBeta = 0.999;               // np.clip(betas, 0, 0.999)
constexpr float kMinPosteriorVariance = 1e-20f;  // torch.clamp(posterior_variance, min=1e-20)

}  // namespace

std::map<std::string, std::vector<float>> CosineScheduleBuffers() {
  const int n = static_cast<int>(kScheduleSteps);
  std::vector<double> alpha_bar(n + 1);
  for (int k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) / n + kCosineS;
    const double c = std::cos(t / (1 + kCosineS) * std::numbers::pi / 2);
    alpha_bar[k] = c * c;
  }
  const double a0 = alpha_bar[0];
  for (double& a : alpha_bar) a /= a0;

  std::vector<float> betas(n), alphas(n), ac(n), acp(n);
  for (int k = 0; k < n; ++k) {
    const double b = 1 - alpha_bar[k + 1] / alpha_bar[k];
    betas[k] = static_cast<float>(std::clamp(b, 0.0, kMaxBeta));
    alphas[k] = 1.0f - betas[k];
  }
  // torch.cumprod on CPU accumulates float32 input in its acc_type (double) and rounds each
  // output to float32.
  double acc = 1.0;
  for (int k = 0; k < n; ++k) {
    acc *= alphas[k];
    ac[k] = static_cast<float>(acc);
    acp[k] = k == 0 ? 1.0f : ac[k - 1];
  }

  std::map<std::string, std::vector<float>> out;
  auto& sqrt_ac = out["sqrt_alphas_cumprod"];
  auto& sqrt_1mac = out["sqrt_one_minus_alphas_cumprod"];
  auto& log_1mac = out["log_one_minus_alphas_cumprod"];
  auto& sqrt_recip = out["sqrt_recip_alphas_cumprod"];
  auto& sqrt_recipm1 = out["sqrt_recipm1_alphas_cumprod"];
  auto& post_var = out["posterior_variance"];
  auto& post_logvar = out["posterior_log_variance_clipped"];
  auto& coef1 = out["posterior_mean_coef1"];
  auto& coef2 = out["posterior_mean_coef2"];
  auto& p2 = out["p2_loss_weight"];
  for (auto* v : {&sqrt_ac, &sqrt_1mac, &log_1mac, &sqrt_recip, &sqrt_recipm1, &post_var,
                  &post_logvar, &coef1, &coef2, &p2}) {
    v->resize(n);
  }
  for (int k = 0; k < n; ++k) {
    const float one_minus_ac = 1.0f - ac[k];
    sqrt_ac[k] = std::sqrt(ac[k]);
    sqrt_1mac[k] = std::sqrt(one_minus_ac);
    log_1mac[k] = std::log(one_minus_ac);
    const float recip = 1.0f / ac[k];
    sqrt_recip[k] = std::sqrt(recip);
    sqrt_recipm1[k] = std::sqrt(recip - 1.0f);
    post_var[k] = betas[k] * (1.0f - acp[k]) / one_minus_ac;
    post_logvar[k] = std::log(std::max(post_var[k], kMinPosteriorVariance));
    coef1[k] = betas[k] * std::sqrt(acp[k]) / one_minus_ac;
    coef2[k] = (1.0f - acp[k]) * std::sqrt(alphas[k]) / one_minus_ac;
    p2[k] = 1.0f;  // (1 + ac/(1-ac)) ** -0
  }
  out["betas"] = std::move(betas);
  out["alphas_cumprod"] = std::move(ac);
  out["alphas_cumprod_prev"] = std::move(acp);
  return out;
}

}  // namespace lodge::bundle
