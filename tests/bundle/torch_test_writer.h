// Test-only writers for torch.save-style archives: a small protocol-2 pickle emitter and a
// libzip archive writer/copier, so tests can build synthetic checkpoints and damaged copies of
// the golden ones.
#ifndef LODGE_TESTS_BUNDLE_TORCH_TEST_WRITER_H_
#define LODGE_TESTS_BUNDLE_TORCH_TEST_WRITER_H_

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace lodge::bundle::testing {

// Emits pickle opcodes (protocol 2, the forms torch 1.13 writes).
class PickleWriter {
 public:
  PickleWriter();
  PickleWriter& Op(uint8_t op);
  PickleWriter& Mark() { return Op('('); }
  PickleWriter& Str(const std::string& s);  // BINUNICODE
  PickleWriter& Int(int32_t v);             // BININT
  PickleWriter& Float(double v);            // BINFLOAT
  PickleWriter& Global(const std::string& module, const std::string& name);
  PickleWriter& EmptyDict() { return Op('}'); }
  PickleWriter& SetItems() { return Op('u'); }
  // torch._utils._rebuild_tensor_v2((storage, FloatStorage, key, 'cpu', numel), offset, size,
  // stride, False, OrderedDict()).
  PickleWriter& Tensor(const std::string& key, int64_t numel, int64_t offset,
                       const std::vector<int64_t>& size, const std::vector<int64_t>& stride,
                       const std::string& storage_type = "FloatStorage");
  std::string Finish();  // appends STOP

 private:
  PickleWriter& IntTuple(const std::vector<int64_t>& v);
  std::string bytes_;
};

// Writes a stored (uncompressed) zip with the given records (name -> bytes).
void WriteZip(const std::string& path, const std::map<std::string, std::string>& records);
// Reads every record of a zip.
std::map<std::string, std::string> ReadZip(const std::string& path);

// Replaces the first occurrence of `from` by `to` (same length) in `bytes`; fails the test if
// absent or of a different length.
void ReplaceSameLength(std::string* bytes, const std::string& from, const std::string& to);

}  // namespace lodge::bundle::testing

#endif  // LODGE_TESTS_BUNDLE_TORCH_TEST_WRITER_H_
