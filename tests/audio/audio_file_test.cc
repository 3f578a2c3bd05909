// Decoding: formats, channel mixing, and bad input (each must fail with a Status naming the file,
// never crash or hang).
#include "common/audio/audio_file.h"

#include <gtest/gtest.h>
#include <sndfile.h>
#include <sys/resource.h>

#include <cmath>
#include <cstring>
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
      v[f * channels + c] =
          static_cast<float>(0.25 * (c + 1) / channels * std::sin(2 * M_PI * hz * f / sr));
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
  ASSERT_TRUE(
      WriteFileAtomically(path, std::string_view("this is not audio, just some text\n")).ok());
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
  auto bytes =
      ReadFileBytes(testing::TestDataPath("golden/features/fullsong/revelation/revelation.ogg"));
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

TEST(AudioFile, ParallelDecodeOfPcmWavIsIdentical) {
  const std::string path = testing::ScratchDir() + "/long.wav";
  const int64_t frames = 600000;
  const auto v = Sine(frames, 2, 44100, 440);
  ASSERT_TRUE(WriteWavFile(path, v.data(), frames, 2, 44100).ok());
  auto seq = DecodeFile(path);
  DecodeOptions o;
  o.num_threads = 2;
  auto par = DecodeFile(path, o);
  ASSERT_TRUE(seq.ok() && par.ok());
  EXPECT_EQ(seq->samples, par->samples);
}

// Writes `v` with libsndfile in `format`; false if this libsndfile cannot write it.
bool WriteWith(const std::string& path, int format, const std::vector<float>& v, int channels,
               int sr) {
  SF_INFO info;
  std::memset(&info, 0, sizeof info);
  info.samplerate = sr;
  info.channels = channels;
  info.format = format;
  SNDFILE* f = sf_open(path.c_str(), SFM_WRITE, &info);
  if (!f) return false;
  const int64_t frames = static_cast<int64_t>(v.size()) / channels;
  for (int64_t pos = 0; pos < frames; pos += 4096) {
    const int64_t n = std::min<int64_t>(4096, frames - pos);
    sf_writef_float(f, v.data() + pos * channels, n);
  }
  sf_close(f);
  return true;
}

// Peak resident memory of this process so far, in MiB (a high-water mark).
double PeakRssMib() {
  struct rusage u;
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;  // ru_maxrss: KiB on Linux
}

// A FLAC header is a claim: these 1,000 real frames announce 150M (fuzz.audio found it: the
// decoder zero-filled 600 MB for the parallel decode before reading a byte of audio). The claim
// may size buffers only once the last claimed frame decodes; here it does not, so the decode
// reports the real prefix (or a DataLoss naming the file) and memory stays that of 1,000 frames.
TEST(AudioFile, HeaderClaimOfHoursOnAFewBytesAllocatesNothingForIt) {
  const std::string path = testing::ScratchDir() + "/claim.flac";
  const auto v = Sine(1000, 1, 16000, 440);
  ASSERT_TRUE(WriteWith(path, SF_FORMAT_FLAC | SF_FORMAT_PCM_16, v, 1, 16000));
  auto bytes = ReadFileBytes(path);
  ASSERT_TRUE(bytes.ok());
  // STREAMINFO (FLAC format spec): "fLaC", a 4-byte block header, then at byte 18 a big-endian
  // 64-bit field of 20 bits rate, 3 bits channels - 1, 5 bits bits - 1, 36 bits total samples.
  ASSERT_GT(bytes->size(), 26u);
  ASSERT_EQ(std::string(reinterpret_cast<const char*>(bytes->data()), 4), "fLaC");
  uint64_t field = 0;
  for (int i = 0; i < 8; ++i) field = field << 8 | (*bytes)[18 + i];
  ASSERT_EQ(field & ((uint64_t{1} << 36) - 1), 1000u);
  constexpr uint64_t kClaimedFrames = 150000000;
  field = (field & ~((uint64_t{1} << 36) - 1)) | kClaimedFrames;
  for (int i = 7; i >= 0; --i, field >>= 8) (*bytes)[18 + i] = static_cast<uint8_t>(field & 0xff);
  ASSERT_TRUE(WriteFileAtomically(path, bytes->data(), bytes->size()).ok());

  DecodeOptions o;
  o.num_threads = 2;  // the parallel path sized its buffer by the header
  const double before = PeakRssMib();
  auto interleaved = DecodeFile(path, o);
  if (interleaved.ok()) {
    EXPECT_EQ(interleaved->frames(), 1000);
  } else {
    ExpectErrorNamingFile(interleaved.status(), path, StatusCode::kDataLoss);
  }
  auto mono = DecodeMono(path, o);
  if (mono.ok()) {
    EXPECT_EQ(mono->samples.size(), 1000u);
  } else {
    ExpectErrorNamingFile(mono.status(), path, StatusCode::kDataLoss);
  }
  EXPECT_LT(PeakRssMib() - before, 64.0) << "the header's 150M frames were allocated";
}

TEST(AudioFile, TooManyChannelsIsInvalidArgument) {
  const std::string path = testing::ScratchDir() + "/wide.wav";
  const auto v = Sine(100, 65, 8000, 100);
  ASSERT_TRUE(WriteWavFile(path, v.data(), 100, 65, 8000).ok());
  const Status st = DecodeFile(path).status();
  ExpectErrorNamingFile(st, path, StatusCode::kInvalidArgument);
  EXPECT_NE(st.message().find("65 channels"), std::string::npos) << st.ToString();
  DecodeOptions o;
  o.max_channels = 65;
  EXPECT_TRUE(DecodeFile(path, o).ok());
}

// Each compressed format libsndfile >= 1.1 handles decodes to about the right length and
// content (lossy codecs: correlation with the source, encoder delay tolerated).
TEST(AudioFile, CompressedFormatsDecode) {
  const int sr = 48000, frames = 96000;
  const auto v = Sine(frames, 2, sr, 440);
  struct Fmt {
    const char* name;
    int format;
    bool lossless;
  };
  const Fmt fmts[] = {{"x.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, true},
                      {"x.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS, false},
                      {"x.opus", SF_FORMAT_OGG | SF_FORMAT_OPUS, false},
                      {"x.mp3", SF_FORMAT_MPEG | SF_FORMAT_MPEG_LAYER_III, false}};
  for (const Fmt& fmt : fmts) {
    const std::string path = testing::ScratchDir() + "/" + fmt.name;
    ASSERT_TRUE(WriteWith(path, fmt.format, v, 2, sr)) << fmt.name << ": " << sf_strerror(nullptr);
    for (int threads : {1, 2}) {
      DecodeOptions o;
      o.num_threads = threads;
      auto a = DecodeFile(path, o);
      ASSERT_TRUE(a.ok()) << fmt.name << ": " << a.status().ToString();
      EXPECT_EQ(a->channels, 2) << fmt.name;
      EXPECT_EQ(a->sample_rate, sr) << fmt.name;
      EXPECT_NEAR(static_cast<double>(a->frames()), frames, fmt.lossless ? 0 : 4096) << fmt.name;
      if (fmt.lossless) {
        for (int i = 0; i < 2 * frames; i += 1013)
          EXPECT_NEAR(a->samples[i], v[i], 1.0 / 32768) << i;
      } else {
        // Best correlation over small lags (codec delay) must be high.
        double best = 0;
        for (int lag = 0; lag < 2048; lag += 1) {
          double num = 0, ea = 0, eb = 0;
          for (int f = 10000; f < 80000; f += 7) {
            const double x = v[2 * f], y = a->samples[2 * (f + lag)];
            num += x * y;
            ea += x * x;
            eb += y * y;
          }
          best = std::max(best, num / std::sqrt(ea * eb + 1e-30));
        }
        EXPECT_GT(best, 0.95) << fmt.name;
      }
    }
  }
}

}  // namespace
}  // namespace lodge::audio
