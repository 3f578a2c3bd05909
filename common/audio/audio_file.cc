#include "common/audio/audio_file.h"

#include <sndfile.h>
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>

#include "common/base/huge_pages.h"
#include "common/base/logging.h"
#include "common/base/parallel_for.h"

namespace lodge::audio {
namespace {

struct SndfileCloser {
  void operator()(SNDFILE* f) const { sf_close(f); }
};
using SndfilePtr = std::unique_ptr<SNDFILE, SndfileCloser>;

// Values (frames * channels) read per sf_readf_float call when decoding interleaved; a chunk
// holds at least one frame.
constexpr sf_count_t kReadChunkValues = 1 << 17;
// Values per chunk when decoding to mono (small: the chunk buffer is fresh memory per part,
// and a first-touch 4 KiB page costs ~15 us here).
constexpr sf_count_t kMonoChunkValues = 1 << 14;

sf_count_t ChunkFrames(bool mono, int channels) {
  return std::max<sf_count_t>(1, (mono ? kMonoChunkValues : kReadChunkValues) / channels);
}

// The header's frame count is a claim: a few hostile bytes can announce hours of audio. It is
// trusted to size buffers only once the stream shows it holds that many frames, i.e. the last
// claimed frame decodes (one seek; libsndfile's FLAC and Vorbis seeks bisect the stream).
bool LastFrameDecodes(const std::string& path, sf_count_t frames) {
  SF_INFO info;
  std::memset(&info, 0, sizeof info);
  SndfilePtr file(sf_open(path.c_str(), SFM_READ, &info));
  if (!file || !info.seekable || info.frames != frames || info.channels <= 0) return false;
  if (sf_seek(file.get(), frames - 1, SEEK_SET) != frames - 1) return false;
  std::vector<float> last(static_cast<size_t>(info.channels));
  return sf_readf_float(file.get(), last.data(), 1) == 1 && sf_error(file.get()) == SF_ERR_NO_ERROR;
}
// Below this many frames a parallel decode is not worth a second open.
constexpr sf_count_t kMinParallelFrames = 1 << 18;

// Formats whose libsndfile seek lands sample-exactly (see DecodeOptions::num_threads).
bool SeekIsExact(int format) {
  const int major = format & SF_FORMAT_TYPEMASK, sub = format & SF_FORMAT_SUBMASK;
  if (major == SF_FORMAT_FLAC) return true;
  if (major == SF_FORMAT_OGG) return sub == SF_FORMAT_VORBIS;
  if (major == SF_FORMAT_WAV || major == SF_FORMAT_WAVEX || major == SF_FORMAT_AIFF ||
      major == SF_FORMAT_CAF || major == SF_FORMAT_W64 || major == SF_FORMAT_RF64) {
    return sub == SF_FORMAT_PCM_16 || sub == SF_FORMAT_PCM_24 || sub == SF_FORMAT_PCM_32 ||
           sub == SF_FORMAT_PCM_U8 || sub == SF_FORMAT_PCM_S8 || sub == SF_FORMAT_FLOAT ||
           sub == SF_FORMAT_DOUBLE;
  }
  return false;
}

// librosa to_mono of `frames` interleaved frames of `c` channels into out (see MixToMono).
void MixFrames(const float* in, int64_t frames, int c, float* out) {
  if (c == 1) {
    std::copy(in, in + frames, out);
    return;
  }
  const float count = static_cast<float>(c);
  for (int64_t f = 0; f < frames; ++f) {
    const float* frame = in + f * c;
    float sum = frame[0];
    for (int k = 1; k < c; ++k) sum += frame[k];  // float32, channel order (numpy reduce)
    out[f] = sum / count;                         // float32 true_divide
  }
}

// Decodes frames [begin, end) of `path` into dst: interleaved, or mixed to mono (dst then
// holds one value per frame) through a chunk buffer. True iff exactly that many frames were
// read without a decoder error.
bool DecodeRange(const std::string& path, sf_count_t begin, sf_count_t end, int channels, bool mono,
                 float* dst) {
  SF_INFO info;
  std::memset(&info, 0, sizeof info);
  SndfilePtr file(sf_open(path.c_str(), SFM_READ, &info));
  if (!file || info.channels != channels) return false;
  if (begin > 0 && sf_seek(file.get(), begin, SEEK_SET) != begin) return false;
  const sf_count_t chunk_frames = ChunkFrames(mono, channels);
  std::vector<float> chunk(mono ? static_cast<size_t>(chunk_frames) * channels : 0);
  sf_count_t pos = begin;
  while (pos < end) {
    const sf_count_t want = std::min<sf_count_t>(chunk_frames, end - pos);
    if (mono) {
      const sf_count_t got = sf_readf_float(file.get(), chunk.data(), want);
      if (got != want) return false;
      MixFrames(chunk.data(), got, channels, dst + (pos - begin));
    } else {
      const sf_count_t got = sf_readf_float(file.get(), dst + (pos - begin) * channels, want);
      if (got != want) return false;
    }
    pos += want;
  }
  return sf_error(file.get()) == SF_ERR_NO_ERROR;
}

// DecodeFile, or with `mono` the same frames mixed to mono as they are decoded (the result
// then has channels = 1 and `source_channels` receives the file's channel count).
StatusOr<AudioBuffer> Decode(const std::string& path, const DecodeOptions& options, bool mono,
                             int* source_channels);

}  // namespace

StatusOr<AudioBuffer> DecodeFile(const std::string& path, const DecodeOptions& options) {
  return Decode(path, options, /*mono=*/false, nullptr);
}

namespace {

StatusOr<AudioBuffer> Decode(const std::string& path, const DecodeOptions& options, bool mono,
                             int* source_channels) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return ErrnoToStatus(errno, "audio file " + path);
  if (S_ISDIR(st.st_mode)) return InvalidArgumentError("audio file " + path + " is a directory");
  if (st.st_size == 0) return DataLossError("audio file " + path + " is empty (0 bytes)");

  SF_INFO info;
  std::memset(&info, 0, sizeof info);
  SndfilePtr file(sf_open(path.c_str(), SFM_READ, &info));
  if (!file) {
    return DataLossError("cannot decode audio file " + path + ": " + sf_strerror(nullptr));
  }
  if (info.channels <= 0) return InvalidArgumentError("audio file " + path + " has no channels");
  if (info.channels > options.max_channels) {
    return InvalidArgumentError("audio file " + path + " has " + std::to_string(info.channels) +
                                " channels > limit " + std::to_string(options.max_channels));
  }
  if (info.samplerate <= 0) {
    return InvalidArgumentError("audio file " + path + " has an invalid sample rate " +
                                std::to_string(info.samplerate));
  }
  // libsndfile decodes float formats as is and scales integer formats to [-1, 1); clipping stays
  // off (its default), as soundfile leaves it.
  AudioBuffer out;
  out.sample_rate = info.samplerate;
  out.channels = mono ? 1 : info.channels;
  if (source_channels != nullptr) *source_channels = info.channels;
  const int64_t width = mono ? 1 : info.channels;  // stored values per frame
  const bool claims_length = info.frames > 0 && info.frames < SF_COUNT_MAX;
  if (claims_length && info.frames > options.max_frames) {
    return ResourceExhaustedError("audio file " + path +
                                  " is too long: " + std::to_string(info.frames) +
                                  " frames > limit " + std::to_string(options.max_frames));
  }
  const bool known_length = claims_length && LastFrameDecodes(path, info.frames);
  if (known_length && options.num_threads > 1 && info.seekable && SeekIsExact(info.format) &&
      info.frames >= kMinParallelFrames) {
    const int parts = std::min<int>(options.num_threads, 8);
    ReserveHuge(out.samples, static_cast<size_t>(info.frames * width));
    out.samples.resize(static_cast<size_t>(info.frames * width));
    std::vector<char> ok(static_cast<size_t>(parts), 0);
    ParallelRanges(info.frames, parts, [&](int part, int64_t b, int64_t e) {
      ok[part] = DecodeRange(path, b, e, info.channels, mono, out.samples.data() + b * width);
    });
    if (std::all_of(ok.begin(), ok.end(), [](char v) { return v != 0; })) return out;
    // A part came up short (the header's length is wrong, or the stream is damaged): decode
    // sequentially, which reports what really is there.
    out.samples.clear();
  }
  if (known_length) ReserveHuge(out.samples, static_cast<size_t>(info.frames * width));

  const sf_count_t chunk_frames = ChunkFrames(mono, info.channels);
  std::vector<float> chunk(static_cast<size_t>(chunk_frames) * info.channels);
  int64_t total = 0;
  while (true) {
    const sf_count_t got = sf_readf_float(file.get(), chunk.data(), chunk_frames);
    if (got <= 0) break;
    total += got;
    if (total > options.max_frames) {
      return ResourceExhaustedError("audio file " + path + " is too long: more than " +
                                    std::to_string(options.max_frames) + " frames");
    }
    if (mono) {
      const size_t at = out.samples.size();
      out.samples.resize(at + static_cast<size_t>(got));
      MixFrames(chunk.data(), got, info.channels, out.samples.data() + at);
    } else {
      out.samples.insert(out.samples.end(), chunk.begin(), chunk.begin() + got * info.channels);
    }
  }
  const int err = sf_error(file.get());
  if (err != SF_ERR_NO_ERROR) {
    return DataLossError("decoding audio file " + path + " failed after " + std::to_string(total) +
                         " frames: " + sf_error_number(err));
  }
  if (total == 0) return DataLossError("audio file " + path + " contains no audio samples");
  if (claims_length && total < info.frames) {
    GetLogger("features")
        ->warn("audio file {}: stream ended after {} of {} frames (truncated?)", path, total,
               static_cast<int64_t>(info.frames));
  }
  return out;
}

}  // namespace

std::vector<float> MixToMono(const AudioBuffer& audio) {
  const int c = audio.channels;
  if (c == 1) return audio.samples;
  const int64_t n = audio.frames();
  std::vector<float> mono;
  ReserveHuge(mono, static_cast<size_t>(n));
  mono.resize(static_cast<size_t>(n));
  MixFrames(audio.samples.data(), n, c, mono.data());
  return mono;
}

StatusOr<MonoAudio> DecodeMono(const std::string& path, const DecodeOptions& options) {
  // Mixed chunk by chunk as decoded: the same values as MixToMono(DecodeFile(path)), without
  // the interleaved copy.
  LODGE_ASSIGN_OR_RETURN(AudioBuffer audio, Decode(path, options, /*mono=*/true, nullptr));
  MonoAudio out;
  out.sample_rate = audio.sample_rate;
  out.samples = std::move(audio.samples);
  for (size_t i = 0; i < out.samples.size(); ++i) {
    if (!std::isfinite(out.samples[i])) {
      return InvalidArgumentError("audio file " + path + " has a non-finite sample at frame " +
                                  std::to_string(i));
    }
  }
  return out;
}

Status WriteWavFile(const std::string& path, const float* samples, int64_t frames, int channels,
                    int sample_rate, WavSubtype subtype) {
  if (channels <= 0 || sample_rate <= 0 || frames < 0) {
    return InvalidArgumentError("WriteWavFile " + path + ": bad channels/rate/frames");
  }
  SF_INFO info;
  std::memset(&info, 0, sizeof info);
  info.samplerate = sample_rate;
  info.channels = channels;
  info.format =
      SF_FORMAT_WAV | (subtype == WavSubtype::kPcm16 ? SF_FORMAT_PCM_16 : SF_FORMAT_FLOAT);
  SndfilePtr file(sf_open(path.c_str(), SFM_WRITE, &info));
  if (!file)
    return PermissionDeniedError("cannot write WAV file " + path + ": " + sf_strerror(nullptr));
  if (subtype == WavSubtype::kPcm16) {
    // soundfile.write clips float input to int16 (libsndfile's float->int conversion with
    // SFC_SET_CLIPPING on); turn it on so out-of-range samples saturate instead of wrapping.
    sf_command(file.get(), SFC_SET_CLIPPING, nullptr, SF_TRUE);
  }
  const sf_count_t wrote = sf_writef_float(file.get(), samples, frames);
  if (wrote != frames) {
    return ResourceExhaustedError("writing WAV file " + path +
                                  " failed: " + sf_strerror(file.get()));
  }
  return OkStatus();
}

}  // namespace lodge::audio
