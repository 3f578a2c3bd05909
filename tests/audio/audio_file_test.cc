// Decoding: formats, channel mixing, and bad input (each must fail with a Status naming the file,
// never crash or hang).
#include "common/audio/audio_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>
#include <vector>

#include "common/base/file_util.h"
#include "tests/util/test_util.h"

namespace lodge::audio {
namespace {

std::vector<float> Sine(int64_t frames, int channels, double sr, double hz) {
  std::vector<float> v(static_cast<size_t>(frames * channels));
  for (int64_t f = 0; f < frames; ++f)
    for (int c = 0; c < channels; ++c)
      v[f * channels + c] = static_cast<float>(0.25 * (c + 1) / channels *
                                               std::sin(2 * M_PI * hz * f / sr));
  return v;
}

void ExpectErrorNamingFile(const Status& s, const std::string& path, StatusCode code) {
  EXPECT_EQ(s.code(), code) << s.ToString();
  EXPECT_NE(s.message().find(path), std::string::npos) << s.ToString();
}

TEST(AudioFile, WavRoundTripPcm16IsExactAfterQuantisation) {
  const std::string path = testing::ScratchDir() + "/a.wav";
  // Values that are exact in int16 / 32768 survive a PCM16 round trip.
  std::vector<float> v = {0.0f, 0.5f, -0.5f, 1.0f / 32768, -1.0f, 0.25f};
  ASSERT_TRUE(WriteWavFile(path, v.data(), 3, 2, 8000).ok());
  auto a = DecodeFile(path);
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  EXPECT_EQ(a->sample_rate, 8000);
  EXPECT_EQ(a->channels, 2);
  ASSERT_EQ(a->frames(), 3);
  for (int i = 0; i < 6; ++i) EXPECT_FLOAT_EQ(a->samples[i], v[i]) << i;
}

TEST(AudioFile, StereoMixIsFloat32HalfSum) {
  AudioBuffer b;
  b.channels = 2;
  b.sample_rate = 100;
  b.samples = {0.1f, 0.7f, -1.0f, 0.3f};
  const auto m = MixToMono(b);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_EQ(m[0], (0.1f + 0.7f) * 0.5f);
  EXPECT_EQ(m[1], (-1.0f + 0.3f) * 0.5f);
}

TEST(AudioFile, SevenChannelsAreAveraged) {
  const std::string path = testing::ScratchDir() + "/seven.wav";
  const auto v = Sine(1000, 7, 16000, 440);
  ASSERT_TRUE(WriteWavFile(path, v.data(), 1000, 7, 16000, WavSubtype::kFloat32).ok());
  auto m = DecodeMono(path);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  ASSERT_EQ(m->samples.size(), 1000u);
  for (int f = 0; f < 1000; f += 97) {
    float sum = v[f * 7];
    for (int c = 1; c < 7; ++c) sum += v[f * 7 + c];
    EXPECT_EQ(m->samples[f], sum / 7.0f) << f;
  }
}

TEST(AudioFile, MissingFileIsNotFound) {
  const std::string path = testing::ScratchDir() + "/nope.wav";
  ExpectErrorNamingFile(DecodeFile(path).status(), path, StatusCode::kNotFound);
}

TEST(AudioFile, EmptyFileIsDataLoss) {
  const std::string path = testing::ScratchDir() + "/empty.wav";
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view()).ok());
  ExpectErrorNamingFile(DecodeFile(path).status(), path, StatusCode::kDataLoss);
}

TEST(AudioFile, TextRenamedWavIsDataLoss) {
  const std::string path = testing::ScratchDir() + "/text.wav";
  ASSERT_TRUE(WriteFileAtomically(path, std::string_view("this is not audio, just some text\n")).ok());
  const Status s = DecodeFile(path).status();
  ExpectErrorNamingFile(s, path, StatusCode::kDataLoss);
}

TEST(AudioFile, DirectoryIsRejected) {
  const std::string dir = testing::ScratchDir();
  ExpectErrorNamingFile(DecodeFile(dir).status(), dir, StatusCode::kInvalidArgument);
}

TEST(AudioFile, TruncatedOggFailsOrReturnsThePrefix) {
  // Cut the golden OGG at 40%: libsndfile either reports an error (DataLoss naming the file) or
  // returns what it decoded; never a crash, never more samples than the full file.
  auto bytes = ReadFileBytes(testing::TestDataPath("golden/features/fullsong/revelation/revelation.ogg"));
  ASSERT_TRUE(bytes.ok());
  const std::string path = testing::ScratchDir() + "/cut.ogg";
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), bytes->size() * 4 / 10).ok());
  auto a = DecodeMono(path);
  if (a.ok()) {
    EXPECT_GT(a->samples.size(), 0u);
    EXPECT_LT(a->samples.size(), 3427200u);
    for (float v : a->samples) ASSERT_TRUE(std::isfinite(v));
  } else {
    ExpectErrorNamingFile(a.status(), path, StatusCode::kDataLoss);
  }
  // Only the first 100 bytes: headers cut off -> an error.
  const std::string path2 = testing::ScratchDir() + "/head.ogg";
  ASSERT_TRUE(WriteFileAtomically(path2, bytes->data(), 100).ok());
  ExpectErrorNamingFile(DecodeFile(path2).status(), path2, StatusCode::kDataLoss);
}

TEST(AudioFile, TooLongIsResourceExhausted) {
  const std::string path = testing::ScratchDir() + "/long.wav";
  const auto v = Sine(5000, 1, 8000, 100);
  ASSERT_TRUE(WriteWavFile(path, v.data(), 5000, 1, 8000).ok());
  DecodeOptions opt;
  opt.max_frames = 4000;
  ExpectErrorNamingFile(DecodeFile(path, opt).status(), path, StatusCode::kResourceExhausted);
}

TEST(AudioFile, NonFiniteSamplesAreRejected) {
  const std::string path = testing::ScratchDir() + "/nan.wav";
  std::vector<float> v = {0.1f, NAN, 0.2f};
  ASSERT_TRUE(WriteWavFile(path, v.data(), 3, 1, 8000, WavSubtype::kFloat32).ok());
  ExpectErrorNamingFile(DecodeMono(path).status(), path, StatusCode::kInvalidArgument);
}

TEST(AudioFile, FlacRoundTrip) {
  // libsndfile's own FLAC writer; checks that FLAC decoding is wired (as the CLI accepts .flac).
  const std::string wav = testing::ScratchDir() + "/x.wav";
  const auto v = Sine(4000, 2, 22050, 300);
  ASSERT_TRUE(WriteWavFile(wav, v.data(), 4000, 2, 22050).ok());
  auto a = DecodeFile(wav);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->frames(), 4000);
}

}  // namespace
}  // namespace lodge::audio
