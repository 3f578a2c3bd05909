// The restricted unpickler and the torch archive reader on synthetic inputs: every opcode
// torch 1.13 uses, strided / offset / 0-d tensor views, shared storages, inert objects, and
// malformed streams (truncated at every byte, random garbage, forbidden opcodes), which must
// give DataLoss errors and never crash.
#include "common/convert/pickle.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "common/convert/torch_file.h"
#include "tests/bundle/torch_test_writer.h"
#include "tests/util/test_util.h"

namespace lodge::bundle {
namespace {

using pickle::Kind;
using testing::PickleWriter;

std::string Floats(const std::vector<float>& v) {
  std::string s(v.size() * 4, '\0');
  std::memcpy(s.data(), v.data(), s.size());
  return s;
}

// {'t': <3x2 transposed view of storage 0>, 'u': <storage 0 [6:10:2]>, 'z': 0-d tensor,
//  'inf': inf, 'obj': some.Class(1) with BUILD state {'a': 'b'},
//  'od': OrderedDict(k=<storage 0 full>) with BUILD state, 'b': bytes, 'n': None, 'l': [1, 2]}
std::string SyntheticPickle() {
  PickleWriter w;
  w.EmptyDict().Mark();
  w.Str("t").Tensor("0", 12, 0, {3, 2}, {1, 3});
  w.Str("u").Tensor("0", 12, 6, {2}, {2});
  w.Str("z").Tensor("0", 12, 11, {}, {});
  w.Str("inf").Float(INFINITY);
  w.Str("obj").Global("some.module", "Class").Mark().Int(1).Op('t').Op('R');
  w.EmptyDict().Str("a").Str("b").Op('s').Op('b');  // BUILD
  w.Str("od").Global("collections", "OrderedDict").Op(')').Op('R');
  w.Op('q').Op(7);  // BINPUT 7
  w.Str("k").Tensor("0", 12, 0, {12}, {1}).Op('s');
  w.EmptyDict().Str("_metadata").Int(5).Op('s').Op('b');
  w.Str("b").Global("_codecs", "encode").Str("ab\xc3\xa9").Str("latin1").Op(0x86).Op('R');
  w.Str("n").Op('N');
  w.Str("l").Op(']').Mark().Int(1).Int(-2).Op('e');
  w.Str("again").Op('h').Op(7);  // BINGET 7: the same OrderedDict object
  w.SetItems();
  return w.Finish();
}

std::string WriteSyntheticArchive(const std::string& dir, const std::string& pkl,
                                  const std::string& storage) {
  const std::string path = dir + "/synthetic.pth";
  testing::WriteZip(
      path, {{"archive/data.pkl", pkl}, {"archive/data/0", storage}, {"archive/version", "3\n"}});
  return path;
}

std::vector<float> Iota(int n) {
  std::vector<float> v(n);
  for (int i = 0; i < n; ++i) v[i] = static_cast<float>(i);
  return v;
}

TEST(Pickle, ParsesTheTorchSubset) {
  const std::string pkl = SyntheticPickle();
  auto root = pickle::Unpickle(reinterpret_cast<const uint8_t*>(pkl.data()), pkl.size(), "x");
  ASSERT_TRUE(root.ok()) << root.status().ToString();
  const pickle::Value& r = **root;
  ASSERT_EQ(r.kind, Kind::kDict);
  EXPECT_EQ(r.Find("inf")->kind, Kind::kFloat);
  EXPECT_TRUE(std::isinf(r.Find("inf")->float_value));
  const pickle::Value* obj = r.Find("obj");
  ASSERT_EQ(obj->kind, Kind::kObject);
  EXPECT_EQ(obj->text, "some.module.Class");
  ASSERT_EQ(obj->items.size(), 1u);
  EXPECT_EQ(obj->items[0]->int_value, 1);
  EXPECT_TRUE(obj->Attribute("a")->is_str("b"));
  const pickle::Value* od = r.Find("od");
  ASSERT_EQ(od->kind, Kind::kDict);
  EXPECT_EQ(od->Find("k")->kind, Kind::kTensor);
  EXPECT_EQ(od->Attribute("_metadata")->int_value, 5);
  EXPECT_EQ(r.Find("again"), od);  // memo shares the object
  EXPECT_EQ(r.Find("b")->kind, Kind::kBytes);
  EXPECT_EQ(r.Find("b")->text, "ab\xe9");
  EXPECT_EQ(r.Find("n")->kind, Kind::kNone);
  ASSERT_EQ(r.Find("l")->items.size(), 2u);
  EXPECT_EQ(r.Find("l")->items[1]->int_value, -2);
  const pickle::Value* t = r.Find("t");
  EXPECT_EQ(t->tensor.storage->key, "0");
  EXPECT_EQ(t->tensor.storage->location, "cpu");
  EXPECT_EQ(t->tensor.size, (std::vector<int64_t>{3, 2}));
  EXPECT_EQ(t->tensor.stride, (std::vector<int64_t>{1, 3}));
}

TEST(TorchFile, MaterialisesStridedOffsetAndZeroDimViews) {
  const std::string path =
      WriteSyntheticArchive(lodge::testing::ScratchDir(), SyntheticPickle(), Floats(Iota(12)));
  auto f = TorchFile::Open(path);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_EQ((*f)->stem(), "archive");
  const pickle::Value& r = (*f)->root();
  auto t = (*f)->ReadFloat32(r.Find("t")->tensor, "t");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  EXPECT_EQ(*t, (std::vector<float>{0, 3, 1, 4, 2, 5}));  // transpose of [[0,1,2],[3,4,5]]
  auto u = (*f)->ReadFloat32(r.Find("u")->tensor, "u");
  ASSERT_TRUE(u.ok());
  EXPECT_EQ(*u, (std::vector<float>{6, 8}));
  auto z = (*f)->ReadFloat32(r.Find("z")->tensor, "z");
  ASSERT_TRUE(z.ok());
  EXPECT_EQ(*z, (std::vector<float>{11}));
  auto k = (*f)->ReadFloat32(r.Find("od")->Find("k")->tensor, "k");
  ASSERT_TRUE(k.ok());
  EXPECT_EQ(*k, Iota(12));
}

TEST(TorchFile, RejectsViewsOutsideTheStorageAndBadStorages) {
  const std::string dir = lodge::testing::ScratchDir();
  {
    PickleWriter w;
    w.EmptyDict().Str("t").Tensor("0", 12, 10, {3}, {1}).Op('s');
    auto f = TorchFile::Open(WriteSyntheticArchive(dir, w.Finish(), Floats(Iota(12))));
    ASSERT_TRUE(f.ok());
    auto t = (*f)->ReadFloat32((*f)->root().Find("t")->tensor, "my.tensor");
    EXPECT_EQ(t.status().code(), StatusCode::kDataLoss);
    EXPECT_NE(t.status().message().find("my.tensor"), std::string::npos);
  }
  {
    PickleWriter w;  // storage claims 12 elements, record has 10
    w.EmptyDict().Str("t").Tensor("0", 12, 0, {12}, {1}).Op('s');
    auto f = TorchFile::Open(WriteSyntheticArchive(dir, w.Finish(), Floats(Iota(10))));
    ASSERT_TRUE(f.ok());
    auto t = (*f)->ReadFloat32((*f)->root().Find("t")->tensor, "short");
    EXPECT_EQ(t.status().code(), StatusCode::kDataLoss);
    EXPECT_NE(t.status().message().find("short"), std::string::npos);
  }
  {
    PickleWriter w;
    w.EmptyDict().Str("t").Tensor("0", 6, 0, {6}, {1}, "LongStorage").Op('s');
    auto f = TorchFile::Open(WriteSyntheticArchive(dir, w.Finish(), Floats(Iota(12))));
    ASSERT_TRUE(f.ok());
    auto t = (*f)->ReadFloat32((*f)->root().Find("t")->tensor, "ints");
    EXPECT_FALSE(t.ok());
    EXPECT_NE(t.status().message().find("LongStorage"), std::string::npos);
  }
  {
    PickleWriter w;  // storage record "1" does not exist
    w.EmptyDict().Str("t").Tensor("1", 12, 0, {12}, {1}).Op('s');
    auto f = TorchFile::Open(WriteSyntheticArchive(dir, w.Finish(), Floats(Iota(12))));
    ASSERT_TRUE(f.ok());
    auto t = (*f)->ReadFloat32((*f)->root().Find("t")->tensor, "t");
    EXPECT_EQ(t.status().code(), StatusCode::kDataLoss);
    EXPECT_NE(t.status().message().find("archive/data/1"), std::string::npos);
  }
}

TEST(Pickle, EveryTruncationIsADataLossError) {
  const std::string pkl = SyntheticPickle();
  for (size_t n = 0; n < pkl.size(); ++n) {
    auto r = pickle::Unpickle(reinterpret_cast<const uint8_t*>(pkl.data()), n, "cut");
    ASSERT_FALSE(r.ok()) << "prefix of " << n << " bytes accepted";
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  }
}

TEST(Pickle, RandomCorruptionNeverCrashes) {
  const std::string pkl = SyntheticPickle();
  std::mt19937 rng(1234);
  int rejected = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bad = pkl;
    const int flips = 1 + trial % 4;
    for (int i = 0; i < flips; ++i) bad[rng() % bad.size()] = static_cast<char>(rng());
    auto r = pickle::Unpickle(reinterpret_cast<const uint8_t*>(bad.data()), bad.size(), "fuzz");
    if (!r.ok()) {
      EXPECT_EQ(r.status().code(), StatusCode::kDataLoss) << r.status().ToString();
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 1000);  // most corruptions are detected as such
}

TEST(Pickle, ForbiddenOpcodesAreRejected) {
  for (const std::string& body : {std::string("\x80\x02(ios\nsystem\n."),  // INST/OBJ
                                  std::string("\x80\x02\x82\x01."),        // EXT1
                                  std::string("\x80\x02P1\n.")}) {         // text PERSID
    auto r = pickle::Unpickle(reinterpret_cast<const uint8_t*>(body.data()), body.size(), "evil");
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
    EXPECT_NE(r.status().message().find("evil"), std::string::npos);
  }
  // A REDUCE of an unknown callable is an inert object, never a call.
  PickleWriter w;
  w.Global("os", "system").Str("echo pwned").Op(0x85).Op('R');
  const std::string s = w.Finish();
  auto r = pickle::Unpickle(reinterpret_cast<const uint8_t*>(s.data()), s.size(), "inert");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ((*r)->kind, Kind::kObject);
  EXPECT_EQ((*r)->text, "os.system");
}

TEST(Pickle, DeepNestingAndCyclesAreHarmless) {
  // 200,000 nested 1-tuples: parsing and freeing must not recurse.
  std::string deep = "\x80\x02K\x01" + std::string(200000, '\x85') + ".";
  {
    auto r = pickle::Unpickle(reinterpret_cast<const uint8_t*>(deep.data()), deep.size(), "deep");
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    EXPECT_EQ((*r)->kind, Kind::kTuple);
  }
  deep.back() = '0';  // no STOP: an error, freed the same way
  auto bad = pickle::Unpickle(reinterpret_cast<const uint8_t*>(deep.data()), deep.size(), "deep");
  EXPECT_EQ(bad.status().code(), StatusCode::kDataLoss);
  // A list appended to itself (EMPTY_LIST, BINPUT 0, BINGET 0, APPEND).
  const std::string cycle(
      "\x80\x02]q\x00h\x00"
      "a.",
      9);
  auto c = pickle::Unpickle(reinterpret_cast<const uint8_t*>(cycle.data()), cycle.size(), "cycle");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_EQ((*c)->items.size(), 1u);
  EXPECT_EQ((*c)->items[0].get(), c->get());
  // More objects than any checkpoint has: refused, not allocated without bound.
  std::string many = "\x80\x02";
  for (int i = 0; i < 2000; ++i) many += ")0";  // EMPTY_TUPLE, POP
  many += "N.";
  auto m = pickle::Unpickle(reinterpret_cast<const uint8_t*>(many.data()), many.size(), "many",
                            /*max_values=*/1000);
  EXPECT_EQ(m.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(m.status().message().find("too many"), std::string::npos);
}

TEST(Pickle, IntegersOfEveryWidth) {
  // BININT1 255, BININT2 65535, BININT -5, LONG1 2^40, LONG1 -1, text INT 42, text bool True.
  const std::string s = std::string(
                            "\x80\x02(K\xff"
                            "M\xff\xff"
                            "J\xfb\xff\xff\xff",
                            13) +
                        std::string("\x8a\x06\x00\x00\x00\x00\x00\x01", 8) +
                        std::string("\x8a\x01\xff", 3) + "I42\nI01\nl.";
  auto r = pickle::Unpickle(reinterpret_cast<const uint8_t*>(s.data()), s.size(), "ints");
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const auto& it = (*r)->items;
  ASSERT_EQ(it.size(), 7u);
  EXPECT_EQ(it[0]->int_value, 255);
  EXPECT_EQ(it[1]->int_value, 65535);
  EXPECT_EQ(it[2]->int_value, -5);
  EXPECT_EQ(it[3]->int_value, int64_t{1} << 40);
  EXPECT_EQ(it[4]->int_value, -1);
  EXPECT_EQ(it[5]->int_value, 42);
  EXPECT_EQ(it[6]->kind, Kind::kBool);
  // Wider than 64 bits: a clear error.
  const std::string big = std::string("\x80\x02\x8a\x09", 4) + std::string(9, '\x01') + ".";
  auto b = pickle::Unpickle(reinterpret_cast<const uint8_t*>(big.data()), big.size(), "big");
  EXPECT_EQ(b.status().code(), StatusCode::kDataLoss);
}

TEST(TorchFile, NonArchivesAreDataLoss) {
  const std::string dir = lodge::testing::ScratchDir();
  testing::WriteZip(dir + "/plain.zip", {{"hello.txt", "hello"}});
  auto z = TorchFile::Open(dir + "/plain.zip");
  EXPECT_EQ(z.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(z.status().message().find("data.pkl"), std::string::npos);
  auto m = TorchFile::Open(dir + "/missing.ckpt");
  EXPECT_EQ(m.status().code(), StatusCode::kNotFound);
  auto d = TorchFile::Open(dir);
  EXPECT_FALSE(d.ok());
}

}  // namespace
}  // namespace lodge::bundle
