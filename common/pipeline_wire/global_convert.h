// lodge.v1.GlobalTask <-> pipeline::GlobalWindowJob, field for field, so a global window
// crossing the wire samples exactly as in `lodge generate` (proto/lodge/v1/global.proto,
// proto/README.md §5.7).
//
// GlobalWindowJobFromProto size-limits before it allocates: `limits` are the receiving model's
// sizes (frames = N, music_dims = cond_dim, rows = global_sample_len, nfeats = 139), and the
// music tensor must be (frames, music_dims) with exactly that many bytes; every error is
// InvalidArgument naming the field.
//
// Thread safety: pure functions.
#ifndef LODGE_COMMON_TRANSPORT_GLOBAL_CONVERT_H_
#define LODGE_COMMON_TRANSPORT_GLOBAL_CONVERT_H_

#include "common/base/status.h"
#include "common/pipeline/global_stage.h"
#include "lodge/v1/global.pb.h"

namespace lodge::transport {

struct GlobalTaskLimits {
  int frames = 0;      // N
  int music_dims = 0;  // cond_dim
  int rows = 0;        // global_sample_len
  int nfeats = 0;      // 139
};

void GlobalWindowJobToProto(const pipeline::GlobalWindowJob& job, int rows, int nfeats,
                            v1::GlobalTask* out);
StatusOr<pipeline::GlobalWindowJob> GlobalWindowJobFromProto(const v1::GlobalTask& task,
                                                             const GlobalTaskLimits& limits);

}  // namespace lodge::transport

#endif  // LODGE_COMMON_TRANSPORT_GLOBAL_CONVERT_H_
