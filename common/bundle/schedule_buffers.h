// The 13 diffusion schedule buffers of LODGE's GaussianDiffusion (spec §2.5), computed the way
// the official code computes them, for `lodge convert --random` bundles (converted bundles copy
// the checkpoint's own buffers).
//
// Cosine schedule, s = 0.008, n = 1000: alpha_bar(k) = cos^2(((k/n + s)/(1+s)) * pi/2) /
// alpha_bar(0) for k = 0..n, beta_k = clip(1 - alpha_bar(k+1)/alpha_bar(k), 0, 0.999), all in
// float64, then cast to float32; alphas = 1 - beta and everything after it in float32, with cumprod
// accumulated the way torch's CPU kernel does (see schedule_buffers.cc); p2_loss_weight = 1
// (use_p2 false: gamma 0).
//
// Thread-safety: pure function.
#ifndef LODGE_COMMON_BUNDLE_SCHEDULE_BUFFERS_H_
#define LODGE_COMMON_BUNDLE_SCHEDULE_BUFFERS_H_

#include <map>
#include <string>
#include <vector>

namespace lodge::bundle {

// Buffer name (ScheduleBufferNames(), without prefix) -> kScheduleSteps float32 values.
std::map<std::string, std::vector<float>> CosineScheduleBuffers();

}  // namespace lodge::bundle

#endif  // LODGE_COMMON_BUNDLE_SCHEDULE_BUFFERS_H_
