#include "common/base/npy.h"

#include <gtest/gtest.h>

#include "common/base/file_util.h"
#include "tests/util/test_util.h"

namespace lodge {
namespace {

TEST(Npy, RoundTripPreservesShapeDtypeAndValues) {
  const float v[6] = {1.5f, -2.f, 3.25f, 0.f, 1e-7f, -1e7f};
  const std::string path = testing::ScratchDir() + "/a.npy";
  ASSERT_TRUE(WriteNpy(path, MakeNpyFloat32({2, 3}, v)).ok());
  auto back = ReadNpy(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(back->dtype, NpyDtype::kFloat32);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(back->data<float>()[i], v[i]);
}

TEST(Npy, HeaderIsAlignedAndNumpyReadable) {
  const double v[1] = {42.0};
  const auto bytes = SerializeNpy(MakeNpyFloat64({1}, v));
  const size_t header_len = bytes[8] | (bytes[9] << 8);
  EXPECT_EQ((10 + header_len) % 64, 0u);
  const std::string header(bytes.begin() + 10, bytes.begin() + 10 + header_len);
  EXPECT_EQ(header.rfind("{'descr': '<f8', 'fortran_order': False, 'shape': (1,), }", 0), 0u);
}

TEST(Npy, FortranOrderIsReadInCOrder) {
  // (2, 3, 4) int32, element (i, j, k) = 100 i + 10 j + k, stored column-major as numpy writes
  // np.asfortranarray(a): offset i + 2 (j + 3 k).
  std::vector<int32_t> column_major(24);
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 4; ++k) column_major[i + 2 * (j + 3 * k)] = 100 * i + 10 * j + k;
  NpyArray f;
  f.dtype = NpyDtype::kInt32;
  f.shape = {2, 3, 4};
  f.bytes.assign(reinterpret_cast<const uint8_t*>(column_major.data()),
                 reinterpret_cast<const uint8_t*>(column_major.data() + 24));
  auto bytes = SerializeNpy(f);
  std::string text(bytes.begin(), bytes.end());
  const std::string c_flag = "'fortran_order': False,", f_flag = "'fortran_order': True, ";
  const size_t at = text.find(c_flag);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, c_flag.size(), f_flag);  // same length: the header stays aligned
  auto r = ParseNpy(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "f.npy");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->shape, (std::vector<int64_t>{2, 3, 4}));
  const int32_t* c = r->data<int32_t>();
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 4; ++k)
        EXPECT_EQ(c[(i * 3 + j) * 4 + k], 100 * i + 10 * j + k) << i << j << k;
}

TEST(Npy, TruncatedDataIsDataLossNamingTheFile) {
  const float v[4] = {1, 2, 3, 4};
  auto bytes = SerializeNpy(MakeNpyFloat32({4}, v));
  bytes.resize(bytes.size() - 3);
  auto r = ParseNpy(bytes.data(), bytes.size(), "x.npy");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("x.npy"), std::string::npos);
}

TEST(Npy, GarbageIsRejected) {
  const std::string text = "hello, not numpy";
  auto r = ParseNpy(reinterpret_cast<const uint8_t*>(text.data()), text.size(), "t.npy");
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
}

TEST(Npy, MissingFileIsNotFound) {
  EXPECT_EQ(ReadNpy("/nonexistent/dir/f.npy").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace lodge
