// The message-handler fuzz targets (fuzz_targets.h): a real Coordinator (fake backend,
// tests/cluster/fake_pipeline.h) and a real Worker run in this process; the input is cut into
// frames that are sent over inproc:// sockets exactly as a peer would send them, so every
// handler behind ReceiveEnvelope -> ParseEnvelopeBody -> dispatch sees them. After the frames,
// a sync message that the peer always answers proves that it handled them and still serves;
// no answer within kSyncTimeout is a hang and aborts (libFuzzer saves the input).
//
// Input format (a sequence of records until the input ends):
//   op (1 byte), length (2 bytes, little-endian, clamped to what is left), body (length bytes)
//   op % 4 == 0: [LODGE01, body] from worker peer A (coordinator) / from the coordinator (worker)
//   op % 4 == 1: [LODGE01, body] from the client peer (coordinator) / same as 0 (worker)
//   op % 4 == 2: the body split into (op / 4) % 4 + 1 raw frames (bad headers, frame counts),
//                from worker peer A, or from the client peer if (op / 16) % 2 == 1
//   op % 4 == 3: [LODGE01, body] from worker peer B (coordinator) / same as 0 (worker)
// The bodies are meant to be WorkerToCoordinator / ClientRequest / CoordinatorToWorker bytes;
// the seed corpus (gen_corpus.cc) holds valid ones of every message type.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>
#include <zmq.hpp>
#include <zmq_addon.hpp>

#include "common/base/logging.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/clock.h"
#include "common/transport/protocol.h"
#include "common/transport/status_convert.h"
#include "coordinator/coordinator.h"
#include "lodge/v1/client.pb.h"
#include "lodge/v1/worker.pb.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/fuzz/fuzz_targets.h"
#include "worker/worker.h"

namespace lodge::fuzz {
namespace {

constexpr char kModelHash[] = "fuzz:model";
constexpr auto kSyncTimeout = std::chrono::seconds(10);
constexpr uint64_t kSyncRequestId = 0xf022f022f022f022ull;
constexpr char kSyncJob[] = "fuzz-sync";

[[noreturn]] void Hang(const char* what) {
  std::fprintf(stderr, "fuzz: %s did not answer the sync message within %lld s\n", what,
               static_cast<long long>(kSyncTimeout.count()));
  std::abort();
}

struct Record {
  int op;
  std::string body;
};

std::vector<Record> SplitRecords(const uint8_t* data, size_t size) {
  std::vector<Record> out;
  size_t i = 0;
  while (i < size) {
    const int op = data[i++];
    size_t len = 0;
    if (i < size) len = data[i++];
    if (i < size) len |= static_cast<size_t>(data[i++]) << 8;
    len = std::min(len, size - i);
    out.push_back({op, std::string(reinterpret_cast<const char*>(data + i), len)});
    i += len;
  }
  return out;
}

// Sends [prefix..., header, body] or, for raw records, the body cut into frames.
void SendRecord(zmq::socket_t& s, const std::string* identity, const Record& r) {
  std::vector<zmq::message_t> parts;
  if (identity != nullptr) parts.emplace_back(identity->data(), identity->size());
  if (r.op % 4 == 2) {
    const size_t n = static_cast<size_t>((r.op / 4) % 4) + 1;
    const size_t step = r.body.size() / n;
    for (size_t k = 0; k < n; ++k) {
      const size_t begin = k * step, end = k + 1 == n ? r.body.size() : begin + step;
      parts.emplace_back(r.body.data() + begin, end - begin);
    }
  } else {
    parts.emplace_back(transport::kProtocolHeader.data(), transport::kProtocolHeader.size());
    parts.emplace_back(r.body.data(), r.body.size());
  }
  try {
    (void)zmq::send_multipart(s, parts, zmq::send_flags::dontwait);
  } catch (const zmq::error_t&) {
    // A full pipe or a departed peer: the message is lost, as on a real network.
  }
}

void SendProto(zmq::socket_t& s, const std::string* identity,
               const google::protobuf::MessageLite& m) {
  SendRecord(s, identity, {0, m.SerializeAsString()});
}

// Receives one message (body frame last) within `timeout`; false if none came.
bool Receive(zmq::socket_t& s, std::chrono::milliseconds timeout,
             std::vector<zmq::message_t>* parts) {
  parts->clear();
  zmq::pollitem_t item{s.handle(), 0, ZMQ_POLLIN, 0};
  try {
    if (zmq::poll(&item, 1, timeout) <= 0) return false;
    return zmq::recv_multipart(s, std::back_inserter(*parts), zmq::recv_flags::dontwait)
        .has_value();
  } catch (const zmq::error_t&) {
    return false;  // EINTR: libFuzzer's -timeout alarm; the caller polls again
  }
}

std::string UniqueEndpoint(const void* self, const char* what) {
  char buf[80];
  std::snprintf(buf, sizeof buf, "inproc://lodge-fuzz-%p-%s", self, what);
  return buf;
}

// A coordinator with two worker peers and one client peer connected to it.
class CoordinatorRig {
 public:
  CoordinatorRig() : backend_(kModelHash) {
    coordinator::CoordinatorOptions options;
    options.worker_endpoint = UniqueEndpoint(this, "workers");
    options.client_endpoint = UniqueEndpoint(this, "clients");
    options.store_path = ":memory:";
    options.scheduler.output_dir = ScratchDir() + "/coordinator-out";
    options.max_message_bytes = size_t{1} << 20;
    coordinator_ =
        std::make_unique<coordinator::Coordinator>(context_, &backend_, &clock_, options);
    Status st = coordinator_->Start();
    if (!st.ok()) {
      std::fprintf(stderr, "fuzz: coordinator did not start: %s\n", st.ToString().c_str());
      std::abort();
    }
    for (zmq::socket_t* s : {&worker_a_, &worker_b_}) {
      s->set(zmq::sockopt::linger, 0);
      s->connect(coordinator_->worker_endpoint());
    }
    client_.set(zmq::sockopt::linger, 0);
    client_.connect(coordinator_->client_endpoint());
  }
  ~CoordinatorRig() {
    coordinator_->Stop();
    (void)coordinator_->Wait();
  }

  Status Run(const uint8_t* data, size_t size) {
    for (const Record& r : SplitRecords(data, size)) {
      const bool to_client = r.op % 4 == 1 || (r.op % 4 == 2 && (r.op / 16) % 2 == 1);
      SendRecord(to_client ? client_ : r.op % 4 == 3 ? worker_b_ : worker_a_, nullptr, r);
    }
    Status first_error;
    SyncWorker(worker_a_, &first_error);
    SyncWorker(worker_b_, &first_error);
    SyncClient(&first_error);
    return first_error;
  }

 private:
  // A READY with protocol version 0 is always rejected with an Error naming the version.
  void SyncWorker(zmq::socket_t& s, Status* first_error) {
    v1::WorkerToCoordinator sync;
    sync.mutable_ready()->set_protocol_version(0);
    sync.mutable_ready()->set_name(kSyncJob);
    SendProto(s, nullptr, sync);
    const auto deadline = std::chrono::steady_clock::now() + kSyncTimeout;
    std::vector<zmq::message_t> parts;
    while (std::chrono::steady_clock::now() < deadline) {
      if (!Receive(s, std::chrono::milliseconds(100), &parts) || parts.size() != 2) continue;
      v1::CoordinatorToWorker msg;
      if (!msg.ParseFromArray(parts[1].data(), static_cast<int>(parts[1].size()))) continue;
      if (!msg.has_error()) continue;
      Status st = transport::StatusFromProto(msg.error());
      if (st.message().find("worker " + std::string(kSyncJob) + " speaks protocol version 0") !=
          std::string::npos) {
        return;
      }
      if (first_error->ok()) *first_error = st;
    }
    Hang("coordinator (worker socket)");
  }

  void SyncClient(Status* first_error) {
    v1::ClientRequest sync;
    sync.set_request_id(kSyncRequestId);
    // One job at most: the reply stays small however many jobs the inputs submitted (a full
    // list of thousands passed the rig's 1 MiB limit and was answered with an error).
    sync.mutable_list()->set_page_size(1);
    SendProto(client_, nullptr, sync);
    const auto deadline = std::chrono::steady_clock::now() + kSyncTimeout;
    std::vector<zmq::message_t> parts;
    while (std::chrono::steady_clock::now() < deadline) {
      if (!Receive(client_, std::chrono::milliseconds(100), &parts) || parts.size() != 2) continue;
      v1::ClientReply reply;
      if (!reply.ParseFromArray(parts[1].data(), static_cast<int>(parts[1].size()))) continue;
      // (An empty job list leaves the reply's kind unset: match on the request id.)
      if (reply.request_id() == kSyncRequestId && !reply.has_error()) return;
      if (reply.has_error() && first_error->ok()) {
        *first_error = transport::StatusFromProto(reply.error());
      }
    }
    Hang("coordinator (client socket)");
  }

  zmq::context_t context_;
  transport::SystemClock clock_;
  testing::FakeBackend backend_;
  std::unique_ptr<coordinator::Coordinator> coordinator_;
  zmq::socket_t worker_a_{context_, zmq::socket_type::dealer};
  zmq::socket_t worker_b_{context_, zmq::socket_type::dealer};
  zmq::socket_t client_{context_, zmq::socket_type::dealer};
};

// The product executor's first step (worker/pipeline_executor.cc: SegmentJobFromProto) without
// a model; a sync segment answers at once.
class ConvertingExecutor final : public worker::SegmentExecutor {
 public:
  const std::string& model_hash() const override { return hash_; }
  StatusOr<v1::Tensor> Run(const v1::SegmentTask& task, int /*threads*/,
                           const std::atomic<bool>& /*cancelled*/) const override {
    auto job = transport::SegmentJobFromProto(task);
    if (!job.ok()) return job.status();
    return v1::Tensor();
  }

 private:
  std::string hash_ = kModelHash;
};

// A worker connected to a ROUTER that this rig plays the coordinator on.
class WorkerRig {
 public:
  WorkerRig() {
    router_.set(zmq::sockopt::linger, 0);
    router_.bind(UniqueEndpoint(this, "coordinator"));
    worker::WorkerOptions options;
    options.coordinator_endpoint = UniqueEndpoint(this, "coordinator");
    options.capacity = 2;
    options.reconnect_initial = std::chrono::milliseconds(1);
    options.reconnect_max = std::chrono::milliseconds(4);
    options.max_message_bytes = size_t{1} << 20;
    options.name = "fuzz-worker";
    worker_ = std::make_unique<worker::Worker>(context_, &executor_, &clock_, options);
    Status st = worker_->Start();
    if (!st.ok()) {
      std::fprintf(stderr, "fuzz: worker did not start: %s\n", st.ToString().c_str());
      std::abort();
    }
    Sync(nullptr);  // learn the worker's identity from its READY
  }
  ~WorkerRig() {
    worker_->Stop();
    (void)worker_->Wait();
  }

  Status Run(const uint8_t* data, size_t size) {
    for (const Record& r : SplitRecords(data, size)) SendRecord(router_, &identity_, r);
    Status first_error;
    Sync(&first_error);
    return first_error;
  }

 private:
  // Sends a sync segment (again to each new connection: a DISCONNECT makes the worker reconnect)
  // until its result comes back.
  void Sync(Status* first_error) {
    const std::string job = kSyncJob + std::to_string(++syncs_);
    v1::CoordinatorToWorker task;
    task.mutable_segment()->set_job_id(job);
    if (!identity_.empty()) SendProto(router_, &identity_, task);
    const auto deadline = std::chrono::steady_clock::now() + kSyncTimeout;
    std::vector<zmq::message_t> parts;
    while (std::chrono::steady_clock::now() < deadline) {
      if (!Receive(router_, std::chrono::milliseconds(100), &parts) || parts.size() != 3) continue;
      v1::WorkerToCoordinator msg;
      if (!msg.ParseFromArray(parts[2].data(), static_cast<int>(parts[2].size()))) continue;
      if (msg.has_ready()) {
        identity_ = parts[0].to_string();
        if (first_error == nullptr) return;
        SendProto(router_, &identity_, task);
      } else if (msg.has_result() && msg.result().job_id() == job) {
        return;
      } else if (msg.has_result() && msg.result().has_error() && first_error != nullptr &&
                 first_error->ok()) {
        *first_error = transport::StatusFromProto(msg.result().error());
      }
    }
    Hang("worker");
  }

  zmq::context_t context_;
  transport::SystemClock clock_;
  ConvertingExecutor executor_;
  zmq::socket_t router_{context_, zmq::socket_type::router};
  std::unique_ptr<worker::Worker> worker_;
  std::string identity_;
  int syncs_ = 0;
};

}  // namespace

// One rig per process: starting a coordinator per input would measure thread start-up. State
// carries over between inputs (jobs, registered peers), as it does on a real coordinator.
Status FuzzCoordinator(const uint8_t* data, size_t size) {
  static CoordinatorRig rig;
  return rig.Run(data, size);
}

Status FuzzWorker(const uint8_t* data, size_t size) {
  static WorkerRig rig;
  return rig.Run(data, size);
}

Status FuzzSegmentTask(const uint8_t* data, size_t size) {
  v1::SegmentTask task;
  if (!task.ParseFromArray(data, static_cast<int>(size))) {
    return InvalidArgumentError("fuzz: not a SegmentTask");
  }
  auto job = transport::SegmentJobFromProto(task);
  // What the coordinator does with a stored result tensor (here the music, of a known shape).
  (void)transport::SegmentResultFromProto(task.music(), task.window_index(), task.frames(),
                                          task.music_dims());
  return job.status();
}

const std::vector<Target>& AllTargets() {
  static const std::vector<Target> targets = {
      {"pickle", FuzzPickle},
      {"torch_file", FuzzTorchFile},
      {"safetensors", FuzzSafetensors},
      {"npy", FuzzNpy},
      {"bvh", FuzzBvh},
      {"keyframes", FuzzKeyframes},
      {"audio", FuzzAudio},
      {"coordinator", FuzzCoordinator},
      {"worker", FuzzWorker},
      {"segment_task", FuzzSegmentTask},
  };
  return targets;
}

}  // namespace lodge::fuzz
