// Writes the seed corpus of the fuzz targets (tests/fuzz/corpus/<target>/): small valid inputs
// of every format and message type, so the fuzzers start past the first checks. Run by hand
// after a format change: `build/tests/fuzz/lodge_fuzz_gen_corpus tests/fuzz/corpus`
// (the output is committed; nothing runs it at build or test time).
#include <sndfile.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "common/audio/audio_file.h"
#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/bundle/config.h"
#include "common/bundle/safetensors.h"
#include "common/transport/protocol.h"
#include "lodge/v1/client.pb.h"
#include "lodge/v1/worker.pb.h"
#include "tests/bundle/torch_test_writer.h"
#include "tests/cluster/fake_pipeline.h"

namespace fs = std::filesystem;
namespace v1 = lodge::v1;
using lodge::bundle::testing::PickleWriter;

namespace {

// The corpus folder (the command-line argument).
fs::path& Root() {
  static fs::path root;
  return root;
}

void Put(const std::string& target, const std::string& name, const std::string& bytes) {
  fs::create_directories(Root() / target);
  const std::string path = (Root() / target / name).string();
  if (!lodge::WriteFileAtomically(path, bytes.data(), bytes.size()).ok()) {
    std::fprintf(stderr, "cannot write %s\n", path.c_str());
    std::exit(1);
  }
}

std::string FileBytes(const std::string& path) {
  auto s = lodge::ReadFileString(path);
  if (!s.ok()) {
    std::fprintf(stderr, "%s\n", s.status().ToString().c_str());
    std::exit(1);
  }
  return *s;
}

std::string Floats(const std::vector<float>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
}

// A state dict {"w": tensor(2, 3), "b": tensor(3) sharing storage "0", "n": 7, "s": "x"}.
std::string StateDictPickle() {
  PickleWriter p;
  p.EmptyDict().Mark();
  p.Str("w").Tensor("0", 9, 0, {2, 3}, {3, 1});
  p.Str("b").Tensor("0", 9, 6, {3}, {1});
  p.Str("n").Int(7);
  p.Str("f").Float(0.25);
  p.Str("s").Str("x");
  p.SetItems();
  return p.Finish();
}

void PickleAndTorch() {
  const std::string pkl = StateDictPickle();
  Put("pickle", "state_dict.pkl", pkl);
  PickleWriter obj;
  obj.Global("collections", "OrderedDict").Op(')').Op('R').Mark().Str("k").Int(1).SetItems();
  Put("pickle", "ordered_dict.pkl", obj.Finish());
  std::vector<float> storage(9);
  for (int i = 0; i < 9; ++i) storage[i] = 0.5f * static_cast<float>(i);
  const std::string tmp = (fs::temp_directory_path() / "lodge-gen-corpus.pt").string();
  lodge::bundle::testing::WriteZip(
      tmp,
      {{"archive/data.pkl", pkl}, {"archive/data/0", Floats(storage)}, {"archive/version", "3\n"}});
  Put("torch_file", "state_dict.pt", FileBytes(tmp));
  fs::remove(tmp);
}

void Safetensors() {
  std::vector<float> a = {1, 2, 3, 4, 5, 6}, b = {0.5f};
  const std::vector<lodge::bundle::Float32Tensor> tensors = {{"a.weight", {2, 3}, a.data()},
                                                             {"b", {1}, b.data()}};
  const std::string tmp = (fs::temp_directory_path() / "lodge-gen-corpus.safetensors").string();
  const std::string config =
      lodge::bundle::ConfigToJson(lodge::bundle::PresetConfig(lodge::bundle::Preset::kTiny));
  if (!lodge::bundle::WriteSafetensors(tmp, tensors, {{"config", config}}).ok()) std::exit(1);
  Put("safetensors", "tiny_config.safetensors", FileBytes(tmp));
  if (!lodge::bundle::WriteSafetensors(tmp, tensors, {}).ok()) std::exit(1);
  Put("safetensors", "no_metadata.safetensors", FileBytes(tmp));
  fs::remove(tmp);
}

std::string ToString(const std::vector<uint8_t>& v) { return std::string(v.begin(), v.end()); }

void Npy() {
  const float f[6] = {1, 2, 3, 4, 5, 6};
  const double d[2] = {0.5, -1};
  const int64_t i[3] = {1, -2, 3};
  Put("npy", "f4_2x3.npy", ToString(lodge::SerializeNpy(lodge::MakeNpyFloat32({2, 3}, f))));
  Put("npy", "f8_2.npy", ToString(lodge::SerializeNpy(lodge::MakeNpyFloat64({2}, d))));
  Put("npy", "i8_3.npy", ToString(lodge::SerializeNpy(lodge::MakeNpyInt64({3}, i))));
  Put("npy", "f4_scalar.npy", ToString(lodge::SerializeNpy(lodge::MakeNpyFloat32({}, f))));
  // Version 2.0 (4-byte header length), Fortran order, |u1.
  std::string header = "{'descr': '|u1', 'fortran_order': True, 'shape': (2, 2), }";
  while ((12 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string v2 = std::string("\x93NUMPY\x02\x00", 8);
  const uint32_t len = static_cast<uint32_t>(header.size());
  v2.append(reinterpret_cast<const char*>(&len), 4);
  v2 += header + std::string("\x01\x02\x03\x04", 4);
  Put("npy", "u1_fortran_v2.npy", v2);
  Put("npy", "nan_rotation.npy",
      FileBytes(std::string(LODGE_TEST_DATA_DIR) + "/motion/nan_rotation.npy"));
}

void Bvh() {
  Put("bvh", "cmu_standard_tpose.bvh",
      FileBytes(std::string(LODGE_TEST_DATA_DIR) + "/motion/cmu_standard_tpose.bvh"));
  Put("bvh", "two_joints.bvh",
      "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      "\tJOINT Spine\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
      "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.033333\n"
      "0 90 0 0 0 0 10 0 0\n1 90 0 0 45 0 0 0 30\n");
}

void Keyframes() {
  Put("keyframes", "ok.json",
      FileBytes(std::string(LODGE_TEST_DATA_DIR) + "/pipeline/keyframes_ok.json"));
  std::string pose = "[";
  for (int k = 0; k < 139; ++k) pose += (k ? ", " : "") + std::string(k < 4 ? "1" : "0.5");
  pose += "]";
  Put("keyframes", "numbers_and_npy.json",
      "{\"keyframes\": [{\"frame\": 3, \"pose\": " + pose +
          "}, {\"time\": 1.5, \"pose\": \"m.npy:2\"}, {\"frame\": 0, \"pose\": \"rest\"}]}");
}

void Audio() {
  std::vector<float> mono(400), stereo(800);
  for (size_t k = 0; k < mono.size(); ++k) mono[k] = 0.5f * std::sin(0.05f * static_cast<float>(k));
  for (size_t k = 0; k < stereo.size(); ++k)
    stereo[k] = 0.25f * std::cos(0.03f * static_cast<float>(k));
  const std::string tmp = (fs::temp_directory_path() / "lodge-gen-corpus.audio").string();
  if (!lodge::audio::WriteWavFile(tmp, mono.data(), 400, 1, 8000).ok()) std::exit(1);
  Put("audio", "pcm16_mono.wav", FileBytes(tmp));
  if (!lodge::audio::WriteWavFile(tmp, stereo.data(), 400, 2, 8000,
                                  lodge::audio::WavSubtype::kFloat32)
           .ok()) {
    std::exit(1);
  }
  Put("audio", "float_stereo.wav", FileBytes(tmp));
  for (const auto& [name, format] :
       std::map<std::string, int>{{"pcm16_mono.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16},
                                  {"vorbis_mono.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS},
                                  {"pcm16_mono.aiff", SF_FORMAT_AIFF | SF_FORMAT_PCM_16}}) {
    SF_INFO info{};
    info.samplerate = 8000;
    info.channels = 1;
    info.format = format;
    SNDFILE* f = sf_open(tmp.c_str(), SFM_WRITE, &info);
    if (f == nullptr) std::exit(1);
    sf_writef_float(f, mono.data(), static_cast<sf_count_t>(mono.size()));
    sf_close(f);
    Put("audio", name, FileBytes(tmp));
  }
  fs::remove(tmp);
}

// A record of the cluster targets' input format (cluster_targets.cc).
std::string Record(int op, const std::string& body) {
  std::string r(3, '\0');
  r[0] = static_cast<char>(op);
  r[1] = static_cast<char>(body.size() & 0xff);
  r[2] = static_cast<char>((body.size() >> 8) & 0xff);
  return r + body;
}

v1::SegmentTask SmallTask() {
  v1::SegmentTask t;
  t.set_job_id("job-1");
  t.set_window_index(0);
  t.set_attempt(1);
  t.set_frames(4);
  t.set_music_dims(3);
  t.set_nfeats(139);
  t.mutable_music()->add_shape(4);
  t.mutable_music()->add_shape(3);
  t.mutable_music()->set_data(Floats(std::vector<float>(12, 0.25f)));
  auto* c = t.mutable_constraint();
  c->set_frames(4);
  c->set_channels(139);
  c->add_hard_rows(0);
  c->add_soft_rows(2);
  c->add_dims(0);
  c->add_dims(5);
  c->mutable_values()->add_shape(2);
  c->mutable_values()->add_shape(139);
  c->mutable_values()->set_data(Floats(std::vector<float>(2 * 139, 0.1f)));
  t.set_genre(2);
  t.mutable_sampler()->set_steps(10);
  t.mutable_sampler()->set_soft(1.0f);
  t.mutable_noise()->set_seed(42);
  t.mutable_noise()->set_batch_size(1);
  return t;
}

void Cluster() {
  const auto S = [](const google::protobuf::MessageLite& m) { return m.SerializeAsString(); };
  v1::WorkerToCoordinator ready, hb, result, bye, bad_ready;
  ready.mutable_ready()->set_protocol_version(lodge::transport::kProtocolVersion);
  ready.mutable_ready()->set_model_hash("fuzz:model");
  ready.mutable_ready()->set_capacity(1);
  ready.mutable_ready()->set_threads(1);
  ready.mutable_ready()->set_name("seed");
  hb.mutable_heartbeat();
  auto* r = result.mutable_result();
  r->set_job_id("job-1");
  r->set_window_index(0);
  r->set_attempt(1);
  r->mutable_motion()->add_shape(2);
  r->mutable_motion()->add_shape(139);
  r->mutable_motion()->set_data(Floats(std::vector<float>(2 * 139, 0.0f)));
  bye.mutable_disconnect()->set_reason("seed");
  auto* ref = bye.mutable_disconnect()->add_handed_back();
  ref->set_job_id("job-1");
  ref->set_attempt(1);
  bad_ready.mutable_ready()->set_protocol_version(lodge::transport::kProtocolVersion);
  bad_ready.mutable_ready()->set_model_hash("other:model");
  bad_ready.mutable_ready()->set_capacity(1);
  bad_ready.mutable_ready()->set_threads(1);

  v1::ClientRequest submit, status, list, cancel, fetch, workers;
  submit.set_request_id(1);
  *submit.mutable_submit()->mutable_spec() = lodge::testing::FakeSpec("seed", 256, 7);
  status.set_request_id(2);
  status.mutable_status()->set_job_id("job-1");
  list.set_request_id(3);
  list.mutable_list();
  cancel.set_request_id(4);
  cancel.mutable_cancel()->set_job_id("job-1");
  fetch.set_request_id(5);
  fetch.mutable_fetch()->set_job_id("job-1");
  workers.set_request_id(6);
  workers.mutable_workers();

  Put("coordinator", "ready_heartbeat_result_bye.bin",
      Record(0, S(ready)) + Record(0, S(hb)) + Record(0, S(result)) + Record(0, S(bye)));
  Put("coordinator", "submit_status_fetch.bin",
      Record(1, S(submit)) + Record(1, S(status)) + Record(1, S(fetch)) + Record(1, S(cancel)));
  Put("coordinator", "list_workers.bin", Record(1, S(list)) + Record(1, S(workers)));
  Put("coordinator", "two_workers.bin",
      Record(0, S(ready)) + Record(3, S(ready)) + Record(1, S(submit)) + Record(3, S(result)));
  Put("coordinator", "wrong_model_unregistered.bin", Record(0, S(bad_ready)) + Record(3, S(hb)));
  Put("coordinator", "raw_frames.bin",
      Record(2, "LODGE01") + Record(2 + 4, "LODGE99xyz") + Record(2 + 8, "abc"));

  v1::CoordinatorToWorker seg, whb, cancel_seg, error, wbye;
  *seg.mutable_segment() = SmallTask();
  whb.mutable_heartbeat();
  cancel_seg.mutable_cancel()->mutable_segment()->set_job_id("job-1");
  cancel_seg.mutable_cancel()->mutable_segment()->set_attempt(1);
  error.mutable_error()->set_code(v1::ErrorCode(3));
  error.mutable_error()->set_message("seed");
  wbye.mutable_disconnect()->set_reason("seed");
  Put("worker", "segment_cancel.bin", Record(0, S(seg)) + Record(0, S(cancel_seg)));
  Put("worker", "heartbeat_error.bin", Record(0, S(whb)) + Record(0, S(error)));
  Put("worker", "disconnect.bin", Record(0, S(wbye)));
  Put("worker", "raw_frames.bin", Record(2, "LODGE01") + Record(2 + 4, "LODGE02x"));

  Put("segment_task", "small.bin", S(SmallTask()));
  v1::SegmentTask bad = SmallTask();
  bad.mutable_constraint()->add_hard_rows(7);
  Put("segment_task", "row_out_of_range.bin", S(bad));
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s CORPUS_DIR\n", argv[0]);
    return 2;
  }
  Root() = argv[1];
  PickleAndTorch();
  Safetensors();
  Npy();
  Bvh();
  Keyframes();
  Audio();
  Cluster();
  return 0;
}
