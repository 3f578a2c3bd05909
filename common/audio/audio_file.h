// Audio file decoding and writing through libsndfile (>= 1.1: WAV, FLAC, OGG/Vorbis, Opus, MP3,
// AIFF, ...; any channel count, any sample rate), and librosa 0.7.2's mono mix.
//
// Decoding reproduces what librosa 0.7.2 `load()` gets from soundfile: `sf_readf_float` with
// libsndfile's default float normalisation (int16 -> x / 32768) and **no clipping** (lossy
// decoders such as Vorbis may return |x| > 1; see golden/features/fullsong/README.md).
// Mono mix = librosa `to_mono` = `np.mean(y, axis=0)` in float32: the channels are summed in
// float32 in channel order and the sum is divided by the channel count in float32
// (for stereo that is exactly float32((L + R) * 0.5)).
//
// Layout: AudioBuffer::samples is interleaved, frame-major: samples[f * channels + c].
//
// Errors (Status messages name the file): NotFound (no such file), DataLoss (not an audio file,
// unsupported format, decoder error, truncated stream that yields no samples), InvalidArgument
// (zero channels / rate, non-finite samples), ResourceExhausted (longer than the limit below).
//
// Thread safety: the functions are reentrant; each call opens its own SNDFILE handle.
#ifndef LODGE_COMMON_AUDIO_AUDIO_FILE_H_
#define LODGE_COMMON_AUDIO_AUDIO_FILE_H_

#include <cstdint>
#include <string>
#include <vector>

#include "common/base/status.h"

namespace lodge::audio {

// A decoded file: interleaved float32 samples at the native rate.
struct AudioBuffer {
  int sample_rate = 0;
  int channels = 0;
  std::vector<float> samples;  // frames() * channels, interleaved
  int64_t frames() const {
    return channels > 0 ? static_cast<int64_t>(samples.size()) / channels : 0;
  }
};

// A mono signal and its rate.
struct MonoAudio {
  int sample_rate = 0;
  std::vector<float> samples;
  double duration_s() const {
    return sample_rate > 0 ? static_cast<double>(samples.size()) / sample_rate : 0;
  }
};

struct DecodeOptions {
  // Refuse inputs longer than this (samples per channel at the native rate): a guard against
  // absurd or corrupt headers and out-of-memory, not a format limit. Default: 1 hour at 96 kHz
  // (a 20-minute 44.1 kHz song is 53M frames).
  int64_t max_frames = int64_t{3600} * 96000;
  // Refuse files with more channels than this (a song has 1-8; libsndfile accepts up to 1024,
  // and a 1024-channel header on a few bytes would otherwise size every buffer by it).
  int max_channels = 64;
  // Decode with this many threads, each opening the file and seeking to its part. Used only
  // for formats whose seeking is sample-exact in libsndfile (WAV/AIFF/CAF PCM and float, FLAC,
  // Ogg/Vorbis: checked bit for bit against the sequential decode in tests); other formats
  // (MP3, Opus, ...) and files whose parts do not decode to the header's length fall back to
  // one sequential pass. The result never depends on it.
  int num_threads = 1;
};

// Decodes the whole file. Fails (DataLoss) if the decoder reports an error or the stream yields
// no samples; a stream that ends before its header's frame count without a decoder error (a
// cut-off OGG page) is returned as far as it decoded, with a warning logged.
StatusOr<AudioBuffer> DecodeFile(const std::string& path, const DecodeOptions& options = {});

// librosa 0.7.2 `to_mono` (see the header comment). A mono buffer is returned unchanged.
std::vector<float> MixToMono(const AudioBuffer& audio);

// The values of MixToMono(DecodeFile(path)), mixed chunk by chunk as they are decoded (no
// interleaved copy of the whole file); rejects non-finite samples (librosa's valid_audio would
// raise).
StatusOr<MonoAudio> DecodeMono(const std::string& path, const DecodeOptions& options = {});

// PCM sub-formats for WriteWavFile.
enum class WavSubtype { kPcm16, kFloat32 };

// Writes interleaved samples as a WAV file (libsndfile; PCM16 like soundfile.write's default
// for .wav, which EDGE's 5 s slices use). Errors name the path.
Status WriteWavFile(const std::string& path, const float* samples, int64_t frames, int channels,
                    int sample_rate, WavSubtype subtype = WavSubtype::kPcm16);

}  // namespace lodge::audio

#endif  // LODGE_COMMON_AUDIO_AUDIO_FILE_H_
