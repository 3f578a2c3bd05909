// Transport: Status <-> ErrorCode, tensors, framing validation over a real ROUTER/DEALER pair
// (inproc), CURVE key files.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <zmq_addon.hpp>

#include "common/base/file_util.h"
#include "common/transport/curve.h"
#include "common/transport/envelope.h"
#include "common/transport/protocol.h"
#include "common/transport/status_convert.h"
#include "common/transport/tensor_convert.h"
#include "lodge/v1/client.pb.h"
#include "tests/util/test_util.h"

namespace lodge::transport {
namespace {

TEST(StatusConvertTest, EveryCodeRoundTripsOneToOne) {
  for (int c = 0; c <= static_cast<int>(StatusCode::kUnauthenticated); ++c) {
    const Status st =
        c == 0 ? OkStatus() : Status(static_cast<StatusCode>(c), "msg " + std::to_string(c));
    const v1::Error e = StatusToProto(st);
    EXPECT_EQ(static_cast<int>(e.code()), c);
    EXPECT_EQ(v1::ErrorCode_Name(e.code()), std::string(StatusCodeName(st.code())));
    EXPECT_EQ(StatusFromProto(e), st);
  }
}

TEST(StatusConvertTest, UnknownCodeFromANewerPeerBecomesUnknown) {
  v1::Error e;
  e.set_code(static_cast<v1::ErrorCode>(42));
  e.set_message("future");
  const Status st = StatusFromProto(e);
  EXPECT_EQ(st.code(), StatusCode::kUnknown);
  EXPECT_NE(st.message().find("42"), std::string::npos);
}

TEST(TensorConvertTest, RoundTripAndShapeErrorsNameTheTensor) {
  const std::vector<float> v = {1, 2, 3, 4, 5, 6};
  v1::Tensor t;
  TensorToProto(v.data(), {2, 3}, &t);
  auto back = TensorFromProto(t, {2, -1}, "x");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(*back, v);
  auto bad = TensorFromProto(t, {3, 2}, "music");
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("music"), std::string::npos);
  t.set_data(t.data().substr(0, 20));
  EXPECT_FALSE(TensorFromProto(t, {2, 3}, "x").ok());
  EXPECT_FALSE(AllFinite({1.0f, std::numeric_limits<float>::infinity()}));
}

class EnvelopeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    router_.bind("inproc://envelope-test");
    dealer_.connect("inproc://envelope-test");
  }
  // Sends raw frames from the dealer and receives them on the router.
  StatusOr<Envelope> Roundtrip(const std::vector<std::string>& frames, size_t max = 1024) {
    std::vector<zmq::const_buffer> bufs;
    for (const auto& f : frames) bufs.push_back(zmq::buffer(f));
    zmq::send_multipart(dealer_, bufs);
    zmq::pollitem_t item{router_.handle(), 0, ZMQ_POLLIN, 0};
    zmq::poll(&item, 1, std::chrono::milliseconds(5000));
    return ReceiveEnvelope(router_, true, max);
  }
  zmq::context_t ctx_;
  zmq::socket_t router_{ctx_, zmq::socket_type::router};
  zmq::socket_t dealer_{ctx_, zmq::socket_type::dealer};
};

TEST_F(EnvelopeTest, AcceptsAWellFormedMessage) {
  v1::ClientRequest req;
  req.mutable_list();
  ASSERT_TRUE(SendEnvelope(dealer_, nullptr, req, kDefaultMaxMessageBytes).ok());
  zmq::pollitem_t item{router_.handle(), 0, ZMQ_POLLIN, 0};
  zmq::poll(&item, 1, std::chrono::milliseconds(5000));
  auto env = ReceiveEnvelope(router_, true, 1024);
  ASSERT_TRUE(env.ok()) << env.status().ToString();
  v1::ClientRequest back;
  ASSERT_TRUE(ParseEnvelopeBody(env->body, &back, "p").ok());
  EXPECT_TRUE(back.has_list());
  EXPECT_FALSE(env->identity.empty());
}

TEST_F(EnvelopeTest, RefusesToSendAMessageOverTheLimitNamingBothSizes) {
  v1::ClientRequest req;
  req.mutable_submit()->mutable_spec()->set_features_npy(std::string(5000, 'x'));
  const Status st = SendEnvelope(dealer_, nullptr, req, 4096);
  EXPECT_EQ(st.code(), StatusCode::kResourceExhausted);
  EXPECT_NE(st.message().find("4096"), std::string::npos) << st.ToString();
  EXPECT_NE(st.message().find("--max-message-mb"), std::string::npos) << st.ToString();
  // Nothing was sent: the next message through is the small one.
  req.mutable_list();
  ASSERT_TRUE(SendEnvelope(dealer_, nullptr, req, 4096).ok());
  zmq::pollitem_t item{router_.handle(), 0, ZMQ_POLLIN, 0};
  zmq::poll(&item, 1, std::chrono::milliseconds(5000));
  auto env = ReceiveEnvelope(router_, true, 4096);
  ASSERT_TRUE(env.ok()) << env.status().ToString();
  v1::ClientRequest back;
  ASSERT_TRUE(ParseEnvelopeBody(env->body, &back, "p").ok());
  EXPECT_TRUE(back.has_list());
}

TEST_F(EnvelopeTest, RejectsWrongFrameCount) {
  auto env = Roundtrip({std::string(kProtocolHeader), "a", "b"});
  EXPECT_EQ(env.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(env.status().message().find("3 frames"), std::string::npos);
}

TEST_F(EnvelopeTest, RejectsUnknownProtocolVersionAsUnimplemented) {
  auto env = Roundtrip({"LODGE99", "x"});
  EXPECT_EQ(env.status().code(), StatusCode::kUnimplemented);
  EXPECT_NE(env.status().message().find("LODGE99"), std::string::npos);
}

TEST_F(EnvelopeTest, RejectsGarbageHeader) {
  EXPECT_EQ(Roundtrip({"GET / HTTP/1.1", "x"}).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(EnvelopeTest, RejectsOversizeBody) {
  auto env = Roundtrip({std::string(kProtocolHeader), std::string(2000, 'x')}, 1024);
  EXPECT_EQ(env.status().code(), StatusCode::kResourceExhausted);
  EXPECT_NE(env.status().message().find("1024"), std::string::npos);
}

TEST_F(EnvelopeTest, UnparseableBodyIsInvalidArgumentNamingThePeer) {
  v1::ClientRequest req;
  Status st = ParseEnvelopeBody(std::string("\xff\xff\xff", 3), &req, "client peer 00ab");
  EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("client peer 00ab"), std::string::npos);
}

TEST(CurveTest, KeygenFilesRoundTripAndSecretIsPrivate) {
  auto keys = GenerateCurveKeyPair();
  ASSERT_TRUE(keys.ok()) << keys.status().ToString();
  const std::string prefix = lodge::testing::ScratchDir() + "/node";
  ASSERT_TRUE(WriteCurveKeyFiles(prefix, *keys).ok());
  auto back = ReadCurveKeyFile(prefix + ".key");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->public_key, keys->public_key);
  EXPECT_EQ(back->secret_key, keys->secret_key);
  struct stat st;
  ASSERT_EQ(stat((prefix + ".key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto pub = ReadCurveKeyFile(prefix + ".pub", /*public_only=*/true);
  ASSERT_TRUE(pub.ok());
  EXPECT_EQ(pub->public_key, keys->public_key);
  EXPECT_FALSE(ReadCurveKeyFile(prefix + ".pub").ok());  // no secret in a .pub
  auto allow = ReadCurveAllowList(prefix + ".pub");
  ASSERT_TRUE(allow.ok());
  EXPECT_EQ(allow->count(keys->public_key), 1u);
  auto secret_in_list = ReadCurveAllowList(prefix + ".key");
  EXPECT_FALSE(secret_in_list.ok());
  ASSERT_TRUE(WriteFileAtomically(prefix + ".bad", "not-a-key\n").ok());
  auto bad = ReadCurveAllowList(prefix + ".bad");
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find(".bad:1"), std::string::npos);
}

}  // namespace
}  // namespace lodge::transport
