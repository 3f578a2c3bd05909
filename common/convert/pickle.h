// A restricted, non-executing unpickler for the files torch.save writes (pickle protocol 2, as
// torch 1.13 emits it, plus the few protocol 3-4 opcodes that cost nothing).
//
// It builds an inert value tree and never runs anything. Understood:
//   * None, bool, int (up to 64 bits), float (incl. inf/nan), str, bytes (BINBYTES or the
//     protocol-2 `_codecs.encode(str, 'latin1')` form), tuple, list, dict;
//   * `collections.OrderedDict()` -> an ordered dict; its BUILD state (the `_metadata`
//     attribute of a state_dict) is kept as the dict's `state`;
//   * tensors: `torch._utils._rebuild_tensor_v2(storage, storage_offset, size, stride, ...)`
//     where storage is a persistent id ('storage', <torch.XStorage>, key, location, numel)
//     (BINPERSID), and `torch._utils._rebuild_parameter(tensor, ...)`; 0-d tensors have an
//     empty size;
//   * any other class or callable (GLOBAL + REDUCE / NEWOBJ / BUILD): an inert Object holding
//     the class name, its arguments and its state (e.g. Lightning callbacks, the Normalizer).
// Anything else (INST/OBJ, EXT*, text PERSID, ints beyond 64 bits, malformed streams, stack
// underflow, a truncated stream) is a DataLoss error naming the file and the byte offset.
//
// Hand-written because no Debian package offers a pickle parser for C/C++; a general unpickler
// would also execute code, which this one must never do.
//
// Values are shared (the memo can hand out the same object twice, e.g. shared storages), so
// nodes are std::shared_ptr. The root returned by Unpickle owns the whole tree: nested values
// are valid while the root is alive (when it goes, every node is unlinked first, so deep
// nesting or cycles in a crafted stream cannot overflow the stack or leak).
// Limits: at most `max_values` values per stream (DataLoss beyond; a real checkpoint's data.pkl
// makes ~10^4-10^5, each ~250 bytes).
// Thread-safety: a parsed tree is immutable by convention; parsing is a pure function.
#ifndef LODGE_COMMON_CONVERT_PICKLE_H_
#define LODGE_COMMON_CONVERT_PICKLE_H_

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/base/status.h"

namespace lodge::bundle::pickle {

struct Value;
using ValuePtr = std::shared_ptr<Value>;

// A torch storage referenced by a persistent id: the archive record `<stem>/data/<key>`.
struct StorageRef {
  std::string type;      // "FloatStorage", "DoubleStorage", ... (torch.<type>)
  std::string key;       // record name under data/
  std::string location;  // "cpu", "cuda:0", ...
  int64_t numel = 0;     // elements in the storage
};

// torch._utils._rebuild_tensor_v2 arguments.
struct TensorRef {
  std::shared_ptr<const StorageRef> storage;
  int64_t storage_offset = 0;  // in elements
  std::vector<int64_t> size;
  std::vector<int64_t> stride;  // in elements
};

enum class Kind {
  kNone,
  kBool,
  kInt,
  kFloat,
  kString,
  kBytes,
  kTuple,
  kList,
  kDict,
  kGlobal,
  kObject,
  kTensor,
  kStorage
};

struct Value {
  Kind kind = Kind::kNone;
  bool bool_value = false;
  int64_t int_value = 0;
  double float_value = 0;
  std::string text;             // kString, kBytes; kGlobal / kObject: "module.name"
  std::vector<ValuePtr> items;  // kTuple, kList; kObject: args
  std::vector<std::pair<ValuePtr, ValuePtr>> entries;  // kDict (insertion order)
  ValuePtr state;                                      // BUILD state (kObject, kDict)
  TensorRef tensor;                                    // kTensor
  std::shared_ptr<const StorageRef> storage;           // kStorage

  bool is_str(const std::string& s) const { return kind == Kind::kString && text == s; }
  // Dict lookup by string key; nullptr if absent or not a dict.
  const Value* Find(const std::string& key) const;
  // The attribute `key` of an object's state dict (obj.__dict__[key]); nullptr if absent.
  const Value* Attribute(const std::string& key) const;
  // "dict", "tensor", "object dld.data.utils.preprocess.Normalizer", ...
  std::string Describe() const;
};

// Parses a whole pickle stream (must end with STOP). `name_for_errors` names the file/record.
inline constexpr size_t kDefaultMaxPickleValues = size_t{1} << 20;
StatusOr<ValuePtr> Unpickle(const uint8_t* data, size_t size, const std::string& name_for_errors,
                            size_t max_values = kDefaultMaxPickleValues);

}  // namespace lodge::bundle::pickle

#endif  // LODGE_COMMON_CONVERT_PICKLE_H_
