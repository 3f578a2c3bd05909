#include "tests/bundle/torch_test_writer.h"

#include <gtest/gtest.h>
#include <zip.h>

#include <cstring>
#include <list>

namespace lodge::bundle::testing {

PickleWriter::PickleWriter() { bytes_ = "\x80\x02"; }

PickleWriter& PickleWriter::Op(uint8_t op) {
  bytes_.push_back(static_cast<char>(op));
  return *this;
}

PickleWriter& PickleWriter::Str(const std::string& s) {
  Op('X');
  for (int i = 0; i < 4; ++i) bytes_.push_back(static_cast<char>(s.size() >> (8 * i)));
  bytes_ += s;
  return *this;
}

PickleWriter& PickleWriter::Int(int32_t v) {
  Op('J');
  const auto u = static_cast<uint32_t>(v);
  for (int i = 0; i < 4; ++i) bytes_.push_back(static_cast<char>(u >> (8 * i)));
  return *this;
}

PickleWriter& PickleWriter::Float(double v) {
  Op('G');
  uint64_t bits;
  std::memcpy(&bits, &v, 8);
  for (int i = 7; i >= 0; --i) bytes_.push_back(static_cast<char>(bits >> (8 * i)));
  return *this;
}

PickleWriter& PickleWriter::Global(const std::string& module, const std::string& name) {
  Op('c');
  bytes_ += module + "\n" + name + "\n";
  return *this;
}

PickleWriter& PickleWriter::IntTuple(const std::vector<int64_t>& v) {
  Mark();
  for (int64_t x : v) Int(static_cast<int32_t>(x));
  return Op('t');
}

PickleWriter& PickleWriter::Tensor(const std::string& key, int64_t numel, int64_t offset,
                                   const std::vector<int64_t>& size,
                                   const std::vector<int64_t>& stride,
                                   const std::string& storage_type) {
  Global("torch._utils", "_rebuild_tensor_v2");
  Mark();
  Mark()
      .Str("storage")
      .Global("torch", storage_type)
      .Str(key)
      .Str("cpu")
      .Int(static_cast<int32_t>(numel));
  Op('t').Op('Q');  // TUPLE, BINPERSID
  Int(static_cast<int32_t>(offset));
  IntTuple(size);
  IntTuple(stride);
  Op(0x89);  // NEWFALSE
  Global("collections", "OrderedDict").Op(')').Op('R');
  Op('t');
  return Op('R');
}

std::string PickleWriter::Finish() {
  Op('.');
  return bytes_;
}

void WriteZip(const std::string& path, const std::map<std::string, std::string>& records) {
  int err = 0;
  zip_t* za = zip_open(path.c_str(), ZIP_CREATE | ZIP_TRUNCATE, &err);
  ASSERT_NE(za, nullptr) << "cannot create " << path;
  for (const auto& [name, bytes] : records) {
    zip_source_t* src = zip_source_buffer(za, bytes.data(), bytes.size(), 0);
    ASSERT_NE(src, nullptr);
    const zip_int64_t idx = zip_file_add(za, name.c_str(), src, ZIP_FL_ENC_UTF_8);
    ASSERT_GE(idx, 0) << zip_strerror(za);
    zip_set_file_compression(za, static_cast<zip_uint64_t>(idx), ZIP_CM_STORE, 0);
  }
  ASSERT_EQ(zip_close(za), 0) << "cannot write " << path;
}

std::map<std::string, std::string> ReadZip(const std::string& path) {
  std::map<std::string, std::string> out;
  int err = 0;
  zip_t* za = zip_open(path.c_str(), ZIP_RDONLY, &err);
  EXPECT_NE(za, nullptr) << "cannot open " << path;
  if (!za) return out;
  const zip_int64_t n = zip_get_num_entries(za, 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    zip_stat_t st;
    zip_stat_index(za, static_cast<zip_uint64_t>(i), 0, &st);
    std::string bytes(st.size, '\0');
    zip_file_t* f = zip_fopen_index(za, static_cast<zip_uint64_t>(i), 0);
    EXPECT_EQ(zip_fread(f, bytes.data(), st.size), static_cast<zip_int64_t>(st.size));
    zip_fclose(f);
    out[st.name] = std::move(bytes);
  }
  zip_discard(za);
  return out;
}

void ReplaceSameLength(std::string* bytes, const std::string& from, const std::string& to) {
  ASSERT_EQ(from.size(), to.size());
  const size_t p = bytes->find(from);
  ASSERT_NE(p, std::string::npos) << from;
  bytes->replace(p, from.size(), to);
}

void EditedCopy(const std::string& src, const std::string& dst,
                const std::function<void(std::string*)>& edit) {
  auto records = ReadZip(src);
  bool found = false;
  for (auto& [name, bytes] : records) {
    if (name.size() > 9 && name.substr(name.size() - 9) == "/data.pkl") {
      edit(&bytes);
      found = true;
    }
  }
  ASSERT_TRUE(found) << src << " has no data.pkl";
  WriteZip(dst, records);
}

}  // namespace lodge::bundle::testing
