// Writing NumPy .npz archives: a zip of "<name>.npy" members (what numpy.savez writes and
// numpy.load reads). The archive is built in memory with libzip (Debian libzip-dev; members
// deflated) and written atomically (common/base/file_util.h), so a failed write never leaves
// a partial file. .npy serialisation: common/base/npy.h.
//
// Thread safety: pure function.
#ifndef LODGE_COMMON_MOTION_EXPORT_NPZ_H_
#define LODGE_COMMON_MOTION_EXPORT_NPZ_H_

#include <string>
#include <utility>
#include <vector>

#include "common/base/npy.h"
#include "common/base/status.h"

namespace lodge::motion {

// Members in order; names without the ".npy" suffix. Errors name the path.
Status WriteNpz(const std::string& path,
                const std::vector<std::pair<std::string, NpyArray>>& members);
// The same with members already serialised as .npy bytes (e.g. SerializeNpyUnicodeScalar).
Status WriteNpzSerialized(const std::string& path,
                          const std::vector<std::pair<std::string, std::vector<uint8_t>>>& members);

// A 0-d NumPy unicode array ('<U<n>', UTF-32LE, n = text.size()) as .npy v1.0 bytes: what
// np.savez writes for a Python str such as gender='neutral'. REQUIRES: `text` is ASCII.
// (NpyArray holds numbers only, hence this separate writer.)
std::vector<uint8_t> SerializeNpyUnicodeScalar(const std::string& text);

}  // namespace lodge::motion

#endif  // LODGE_COMMON_MOTION_EXPORT_NPZ_H_
