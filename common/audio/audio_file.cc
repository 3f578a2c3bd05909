#include "common/audio/audio_file.h"

#include <sndfile.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>
#include <sys/stat.h>

#include "common/base/logging.h"

namespace lodge::audio {
namespace {

struct SndfileCloser {
  void operator()(SNDFILE* f) const { sf_close(f); }
};
using SndfilePtr = std::unique_ptr<SNDFILE, SndfileCloser>;

// Frames read per sf_readf_float call when the header's frame count is unknown or large.
constexpr sf_count_t kReadChunkFrames = 1 << 16;

}  // namespace

StatusOr<AudioBuffer> DecodeFile(const std::string& path, const DecodeOptions& options) {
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
  if (info.samplerate <= 0) {
    return InvalidArgumentError("audio file " + path + " has an invalid sample rate " +
                                std::to_string(info.samplerate));
  }
  // libsndfile decodes float formats as is and scales integer formats to [-1, 1); clipping stays
  // off (its default), as soundfile leaves it.
  AudioBuffer out;
  out.sample_rate = info.samplerate;
  out.channels = info.channels;
  const bool known_length = info.frames > 0 && info.frames < SF_COUNT_MAX;
  if (known_length && info.frames > options.max_frames) {
    return ResourceExhaustedError("audio file " + path + " is too long: " +
                                  std::to_string(info.frames) + " frames > limit " +
                                  std::to_string(options.max_frames));
  }
  if (known_length) out.samples.reserve(static_cast<size_t>(info.frames) * info.channels);

  std::vector<float> chunk(static_cast<size_t>(kReadChunkFrames) * info.channels);
  int64_t total = 0;
  while (true) {
    const sf_count_t got = sf_readf_float(file.get(), chunk.data(), kReadChunkFrames);
    if (got <= 0) break;
    total += got;
    if (total > options.max_frames) {
      return ResourceExhaustedError("audio file " + path + " is too long: more than " +
                                    std::to_string(options.max_frames) + " frames");
    }
    out.samples.insert(out.samples.end(), chunk.begin(), chunk.begin() + got * info.channels);
  }
  const int err = sf_error(file.get());
  if (err != SF_ERR_NO_ERROR) {
    return DataLossError("decoding audio file " + path + " failed after " + std::to_string(total) +
                         " frames: " + sf_error_number(err));
  }
  if (total == 0) return DataLossError("audio file " + path + " contains no audio samples");
  if (known_length && total < info.frames) {
    GetLogger("features")->warn("audio file {}: stream ended after {} of {} frames (truncated?)",
                                path, total, static_cast<int64_t>(info.frames));
  }
  return out;
}

std::vector<float> MixToMono(const AudioBuffer& audio) {
  const int c = audio.channels;
  if (c == 1) return audio.samples;
  const int64_t n = audio.frames();
  std::vector<float> mono(static_cast<size_t>(n));
  const float count = static_cast<float>(c);
  for (int64_t f = 0; f < n; ++f) {
    const float* frame = audio.samples.data() + f * c;
    float sum = frame[0];
    for (int k = 1; k < c; ++k) sum += frame[k];  // float32, channel order (numpy reduce)
    mono[f] = sum / count;                         // float32 true_divide
  }
  return mono;
}

StatusOr<MonoAudio> DecodeMono(const std::string& path, const DecodeOptions& options) {
  LODGE_ASSIGN_OR_RETURN(AudioBuffer audio, DecodeFile(path, options));
  MonoAudio out;
  out.sample_rate = audio.sample_rate;
  out.samples = MixToMono(audio);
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
  info.format = SF_FORMAT_WAV | (subtype == WavSubtype::kPcm16 ? SF_FORMAT_PCM_16 : SF_FORMAT_FLOAT);
  SndfilePtr file(sf_open(path.c_str(), SFM_WRITE, &info));
  if (!file) return PermissionDeniedError("cannot write WAV file " + path + ": " + sf_strerror(nullptr));
  if (subtype == WavSubtype::kPcm16) {
    // soundfile.write clips float input to int16 (libsndfile's float->int conversion with
    // SFC_SET_CLIPPING on); turn it on so out-of-range samples saturate instead of wrapping.
    sf_command(file.get(), SFC_SET_CLIPPING, nullptr, SF_TRUE);
  }
  const sf_count_t wrote = sf_writef_float(file.get(), samples, frames);
  if (wrote != frames) {
    return ResourceExhaustedError("writing WAV file " + path + " failed: " +
                                  sf_strerror(file.get()));
  }
  return OkStatus();
}

}  // namespace lodge::audio
