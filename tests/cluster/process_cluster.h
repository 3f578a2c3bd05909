// ProcessClusterTest: the fixture of the multi-process cluster tests (cluster_process_test.cc,
// cluster_fault_test.cc). lodge-coordinator and lodge-worker built with the fake pipeline
// (tests/cluster/fake_*_main.cc: the product command lines with the fake seam), and the real
// `lodge` CLI, on tcp://127.0.0.1:* (ports read from the coordinator's LISTENING line). Waits
// are on stdout lines (poll with deadlines) and the coordinator's status watch; no sleeps.
#ifndef LODGE_TESTS_CLUSTER_PROCESS_CLUSTER_H_
#define LODGE_TESTS_CLUSTER_PROCESS_CLUSTER_H_

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "common/base/status.h"
#include "coordinator/job_store.h"
#include "lodge/v1/client.pb.h"
#include "tests/cluster/subprocess.h"

namespace lodge::testing {

inline constexpr int kHeartbeatMs = 200;  // eviction after 600 ms: robust on a loaded machine
inline constexpr int kSongFrames = 6 * 256 + 17;
inline constexpr int kStartMs = 10000;

struct Endpoints {
  std::string workers, clients;
};

// A song for the real product executables (LODGE_COORDINATOR_BIN, LODGE_WORKER_BIN).
struct RealSong {
  std::string bundle;              // <dir>/tiny.safetensors: `lodge convert --random --preset tiny`
  std::string features;            // <dir>/song1300.npy: 2 global windows, 6 local windows
  std::vector<uint8_t> generated;  // what `lodge generate --steps 2 --seed 9` writes for it
};

class ProcessClusterTest : public ::testing::Test {
 protected:
  void SetUp() override;

  // Starts a coordinator; binds tcp://127.0.0.1:* unless endpoints are given. `extra` flags
  // are appended; `env` entries are added to its environment. With expect_listening = false
  // the LISTENING line is not awaited (a coordinator expected to refuse to start).
  std::unique_ptr<Subprocess> StartCoordinator(Endpoints* ep, const std::string& tag,
                                               std::vector<std::string> extra = {},
                                               std::vector<std::string> env = {},
                                               bool expect_listening = true);
  std::unique_ptr<Subprocess> StartWorker(const Endpoints& ep, const std::string& name,
                                          int block_window = -1,
                                          const std::string& model = "model-a",
                                          std::vector<std::string> env = {},
                                          std::vector<std::string> extra = {});
  std::pair<int, std::string> Lodge(std::vector<std::string> args,
                                    std::vector<std::string> env = {});
  // Runs `lodge args...`; returns (exit status, stderr).
  std::pair<int, std::string> LodgeStderr(std::vector<std::string> args,
                                          std::vector<std::string> env = {});
  std::string SubmitSong(const Endpoints& ep);
  // The JobSpec `lodge submit song_ --seed 42 --genre 5` sends.
  v1::JobSpec SubmittedSpec();
  // One request on a fresh client connection (e.g. a spec `lodge submit` would refuse).
  StatusOr<v1::ClientReply> Call(const Endpoints& ep, const v1::ClientRequest& request,
                                 int timeout_ms = 5000);
  StatusOr<v1::JobInfo> WaitTerminal(const Endpoints& ep, const std::string& job,
                                     int timeout_ms = 20000);
  void ExpectOutputMatchesSingleProcessRun(const v1::JobInfo& info);

  // Makes `song` (ASSERTs each step: call it inside ASSERT_NO_FATAL_FAILURE).
  void MakeRealSong(RealSong* song);
  // lodge-coordinator --model song.bundle on tcp://127.0.0.1:* with the store `db` and the
  // output dir `out`, `extra` appended; fills `ep` from its LISTENING line.
  std::unique_ptr<Subprocess> StartRealCoordinator(Endpoints* ep, const RealSong& song,
                                                   const std::string& db, const std::string& out,
                                                   const std::string& log,
                                                   std::vector<std::string> extra = {});
  std::unique_ptr<Subprocess> StartRealWorker(const Endpoints& ep, const RealSong& song,
                                              const std::string& name, const std::string& log,
                                              std::vector<std::string> extra = {});
  // `lodge submit song.features --steps 2 --seed 9` (the flags of song.generated), `lodge wait`
  // and `lodge get -o got_dir`: the job id; a non-zero exit fails the test.
  std::string SubmitWaitGet(const Endpoints& ep, const RealSong& song, const std::string& got_dir);
  // got_dir/song1300.npy (what SubmitWaitGet fetched) equals song.generated, byte for byte.
  void ExpectGotMatchesGenerate(const RealSong& song, const std::string& got_dir);
  // SIGTERM to the coordinator, then to each worker; each must exit 0 within 10 s.
  void StopCleanly(Subprocess& coordinator, std::vector<std::unique_ptr<Subprocess>>& workers);
  std::vector<coordinator::AttemptRow> Attempts(const std::string& job);
  // The text of a file the test's processes wrote (their stderr logs), "" if none.
  std::string FileText(const std::string& path);

  std::string dir_, store_, song_;
  int lodge_runs_ = 0;
};

}  // namespace lodge::testing

#endif  // LODGE_TESTS_CLUSTER_PROCESS_CLUSTER_H_
