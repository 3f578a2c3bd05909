// The cluster as separate processes on loopback (label integration): lodge-coordinator and
// lodge-worker built with the fake pipeline (tests/cluster/fake_*_main.cc: the product
// command lines with the fake seam), and the real `lodge` CLI. kill -9 of a worker mid-segment,
// SIGSTOP (a hung worker) eviction, kill -9 of the coordinator and restart from the store, and
// the job CLI (`status --json`, the table, `wait` exit codes). Waits are on stdout lines
// (poll with deadlines) and the coordinator's status watch; no sleeps.
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "common/pipeline/generate.h"
#include "common/pipeline/genre.h"
#include "common/pipeline_wire/segment_convert.h"
#include "common/transport/client.h"
#include "coordinator/job_store.h"
#include "tests/cluster/fake_pipeline.h"
#include "tests/cluster/process_cluster.h"
#include "tests/cluster/subprocess.h"
#include "tests/util/test_util.h"

namespace lodge::testing {
namespace {

class ClusterProcessTest : public ProcessClusterTest {};

TEST_F(ClusterProcessTest, KillDashNineWorkerMidSegmentIsRequeuedAndOutputIsByteIdentical) {
  Endpoints ep;
  auto coordinator = StartCoordinator(&ep, "1");
  auto a = StartWorker(ep, "a", /*block_window=*/2);
  const std::string job = SubmitSong(ep);
  ASSERT_TRUE(a->ReadLineStartingWith("STARTED " + job + " 2 ", kStartMs)) << a->output();
  auto b = StartWorker(ep, "b");
  a->Signal(SIGKILL);
  EXPECT_EQ(a->Wait(5000), 128 + SIGKILL);
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectOutputMatchesSingleProcessRun(*info);
  int lost = 0;
  for (const auto& at : Attempts(job)) {
    if (at.idx == 2 && at.attempt == 1) {
      EXPECT_EQ(at.outcome, "lost");
      EXPECT_NE(at.reason.find("evicted"), std::string::npos) << at.reason;
      ++lost;
    }
  }
  EXPECT_EQ(lost, 1);
}

TEST_F(ClusterProcessTest, HungWorkerIsEvictedAndItsSegmentRunsElsewhere) {
  Endpoints ep;
  auto coordinator = StartCoordinator(&ep, "1");
  auto a = StartWorker(ep, "a", /*block_window=*/1);
  const std::string job = SubmitSong(ep);
  ASSERT_TRUE(a->ReadLineStartingWith("STARTED " + job + " 1 ", kStartMs));
  a->Signal(SIGSTOP);  // stops heartbeating
  auto b = StartWorker(ep, "b");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED);
  ExpectOutputMatchesSingleProcessRun(*info);
  auto [rc, out] = Lodge({"workers", "--json"}, {"LODGE_COORDINATOR=" + ep.clients});
  ASSERT_EQ(rc, 0) << out;
  auto j = nlohmann::json::parse(out);
  ASSERT_EQ(j["workers"].size(), 1u) << out;
  EXPECT_EQ(j["workers"][0]["name"], "b");
  bool evicted = false;
  for (const auto& at : Attempts(job)) {
    evicted |= at.idx == 1 && at.outcome == "lost" &&
               at.reason.find("worker a evicted") != std::string::npos;
  }
  EXPECT_TRUE(evicted);
  a->Signal(SIGKILL);
  a->Signal(SIGCONT);
}

TEST_F(ClusterProcessTest, KillDashNineCoordinatorThenRestartFinishesWithoutRecomputing) {
  Endpoints ep;
  auto c1 = StartCoordinator(&ep, "1");
  auto a = StartWorker(ep, "a", /*block_window=*/3);
  const std::string job = SubmitSong(ep);
  // Capacity 1: windows 0-2 are done and stored before window 3 is dispatched.
  ASSERT_TRUE(a->ReadLineStartingWith("STARTED " + job + " 3 ", kStartMs));
  c1->Signal(SIGKILL);
  EXPECT_EQ(c1->Wait(5000), 128 + SIGKILL);
  a->Signal(SIGKILL);
  Endpoints same = ep;
  auto c2 = StartCoordinator(&same, "2");  // same store, same endpoints
  ASSERT_EQ(same.clients, ep.clients);
  auto b = StartWorker(ep, "b");
  auto info = WaitTerminal(ep, job);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  ASSERT_EQ(info->state(), v1::JOB_SUCCEEDED) << info->error().message();
  ExpectOutputMatchesSingleProcessRun(*info);
  std::map<int, std::vector<std::string>> per_window;
  for (const auto& at : Attempts(job)) per_window[at.idx].push_back(at.outcome);
  ASSERT_EQ(per_window.size(), 6u);
  for (int w : {0, 1, 2, 4, 5}) {
    EXPECT_EQ(per_window[w], std::vector<std::string>{"ok"}) << "window " << w << " was recomputed";
  }
  EXPECT_EQ(per_window[3], (std::vector<std::string>{"interrupted", "ok"}));
}

TEST_F(ClusterProcessTest, CliStatusJsonTableAndWaitExitCodes) {
  Endpoints ep;
  auto coordinator = StartCoordinator(&ep, "1");
  const std::vector<std::string> env = {"LODGE_COORDINATOR=" + ep.clients};

  // No worker yet: a job stays RUNNING; cancel it; wait exits kExitCancelled (3).
  const std::string cancelled = SubmitSong(ep);
  auto [rc, out] = Lodge({"cancel", cancelled}, env);
  EXPECT_EQ(rc, 0) << out;
  std::tie(rc, out) = Lodge({"wait", cancelled}, env);
  EXPECT_EQ(rc, 3) << out;

  auto w = StartWorker(ep, "w");
  const std::string good = SubmitSong(ep);
  std::tie(rc, out) = Lodge({"wait", good, "--coordinator", ep.clients});
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find(good + " SUCCEEDED"), std::string::npos) << out;

  // A song shorter than one window: `lodge submit` refuses it (cluster_fault_test); sent
  // anyway (the fake coordinator does not check at submit), it fails: wait exits 1.
  v1::ClientRequest short_req;
  *short_req.mutable_submit()->mutable_spec() = SubmittedSpec();
  const auto npy = FakeFeaturesNpy(100, 1);
  short_req.mutable_submit()->mutable_spec()->set_features_npy(std::string(npy.begin(), npy.end()));
  auto short_reply = Call(ep, short_req);
  ASSERT_TRUE(short_reply.ok() && !short_reply->submit().job_id().empty());
  const std::string failed = short_reply->submit().job_id();
  std::tie(rc, out) = Lodge({"wait", failed}, env);
  EXPECT_EQ(rc, 1) << out;

  std::tie(rc, out) = Lodge({"status", good, "--json"}, env);
  ASSERT_EQ(rc, 0) << out;
  auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["job"], good);
  EXPECT_EQ(j["song"], "dance_song");
  EXPECT_EQ(j["state"], "SUCCEEDED");
  EXPECT_EQ(j["windows_done"], 6);
  EXPECT_EQ(j["windows_total"], 6);
  EXPECT_EQ(j["retries"], 0);

  EXPECT_TRUE(j["created_unix"].is_number()) << out;
  EXPECT_TRUE(j["finished_unix"].is_number()) << out;
  // The run time is its own field (from the global stage's start), apart from the age.
  ASSERT_TRUE(j["started_unix"].is_number()) << out;
  EXPECT_GE(j["started_unix"].get<double>(), j["created_unix"].get<double>()) << out;
  ASSERT_TRUE(j["run_seconds"].is_number()) << out;
  EXPECT_NEAR(j["run_seconds"].get<double>(),
              j["finished_unix"].get<double>() - j["started_unix"].get<double>(), 1e-3);
  EXPECT_TRUE(j["global_steps_total"].is_null()) << "only QUEUED jobs report global steps";
  // Absolute (the coordinator makes its --output-dir absolute).
  ASSERT_TRUE(j["output_path"].is_string()) << out;
  EXPECT_TRUE(std::filesystem::path(j["output_path"].get<std::string>()).is_absolute()) << out;

  // Workers: sorted rows with the address the coordinator sees (loopback here).
  std::tie(rc, out) = Lodge({"workers", "--json"}, env);
  ASSERT_EQ(rc, 0) << out;
  j = nlohmann::json::parse(out);
  ASSERT_EQ(j["workers"].size(), 1u) << out;
  EXPECT_EQ(j["workers"][0]["address"], "127.0.0.1") << out;
  std::tie(rc, out) = Lodge({"workers"}, env);
  ASSERT_EQ(rc, 0) << out;
  {
    std::istringstream table(out);
    std::string head, first;
    std::getline(table, head);
    std::getline(table, first);
    std::istringstream hs(head), rs(first);
    std::vector<std::string> h{std::istream_iterator<std::string>(hs), {}};
    std::vector<std::string> r{std::istream_iterator<std::string>(rs), {}};
    EXPECT_EQ(h, (std::vector<std::string>{"WORKER", "ADDRESS", "STATE", "THREADS", "DONE", "MODEL",
                                           "NUMERICS", "HEARTBEAT"}));
    ASSERT_GE(r.size(), 3u) << out;
    EXPECT_EQ(r[1], "127.0.0.1") << out;
    EXPECT_EQ(r[2], "idle") << out;
  }

  std::tie(rc, out) = Lodge({"list", "--json"}, env);
  ASSERT_EQ(rc, 0);
  j = nlohmann::json::parse(out);
  ASSERT_EQ(j["jobs"].size(), 3u);
  EXPECT_EQ(j["jobs"][2]["state"], "FAILED");
  EXPECT_EQ(j["jobs"][2]["error"]["code"], "FAILED_PRECONDITION");

  // Filters: by state (names as in the table), and the newest N.
  std::tie(rc, out) = Lodge({"list", "--json", "--state", "failed,cancelled"}, env);
  ASSERT_EQ(rc, 0) << out;
  j = nlohmann::json::parse(out);
  ASSERT_EQ(j["jobs"].size(), 2u) << out;
  EXPECT_EQ(j["jobs"][0]["job"], cancelled);
  EXPECT_EQ(j["jobs"][1]["job"], failed);
  std::tie(rc, out) = Lodge({"list", "--json", "--limit", "1", "--since", "1h"}, env);
  ASSERT_EQ(rc, 0) << out;
  j = nlohmann::json::parse(out);
  ASSERT_EQ(j["jobs"].size(), 1u) << out;
  EXPECT_EQ(j["jobs"][0]["job"], failed);
  // Several ids: a JSON array in the order given.
  std::tie(rc, out) = Lodge({"status", good, cancelled, "--json"}, env);
  ASSERT_EQ(rc, 0) << out;
  j = nlohmann::json::parse(out);
  ASSERT_EQ(j.size(), 2u) << out;
  EXPECT_EQ(j[0]["state"], "SUCCEEDED");
  EXPECT_EQ(j[1]["state"], "CANCELLED");
  // Cancelling a job that has ended says so and fails.
  {
    Subprocess cancel({LODGE_CLI_BIN, "cancel", good}, dir_ + "/cancel_stderr.txt", env);
    EXPECT_EQ(cancel.Wait(20000), 1);
    auto err_text = ReadFileString(dir_ + "/cancel_stderr.txt");
    const std::string err = err_text.ok() ? *err_text : "";
    EXPECT_NE(
        err.find("lodge cancel: job " + good + " has already ended (SUCCEEDED); nothing to cancel"),
        std::string::npos)
        << err;
  }

  std::tie(rc, out) = Lodge({"list"}, env);
  ASSERT_EQ(rc, 0);
  std::istringstream lines(out);
  std::string header, row;
  std::getline(lines, header);
  std::istringstream hs(header);
  std::vector<std::string> cols{std::istream_iterator<std::string>(hs), {}};
  EXPECT_EQ(cols, (std::vector<std::string>{"JOB", "SONG", "STATE", "PROGRESS", "RETRIES", "AGE",
                                            "RUNTIME", "ETA"}));
  int rows = 0;
  while (std::getline(lines, row)) {
    ++rows;
    std::istringstream rs(row);
    std::vector<std::string> f{std::istream_iterator<std::string>(rs), {}};
    ASSERT_EQ(f.size(), 8u) << row;
    if (f[0] == good) {
      EXPECT_EQ(f[2], "SUCCEEDED");
      EXPECT_EQ(f[3], "6/6");
      EXPECT_EQ(f[7], "-");
    }
    if (f[0] == cancelled) {
      EXPECT_EQ(f[2], "CANCELLED");
    }
  }
  EXPECT_EQ(rows, 3);

  std::tie(rc, out) = Lodge({"get", good, "-o", dir_ + "/got"}, env);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_EQ(*ReadFileBytes(dir_ + "/got/dance_song.npy"),
            *FakeReference(SubmittedSpec(), "fake:model-a"));

  std::tie(rc, out) = Lodge({"status", "jnope"}, env);
  EXPECT_EQ(rc, 1);
  std::tie(rc, out) =
      Lodge({"list", "--coordinator", "tcp://127.0.0.1:1", "--request-timeout", "300ms"});
  EXPECT_EQ(rc, 4);  // kExitUnavailable
  std::tie(rc, out) = Lodge({"list"}, {"LODGE_COORDINATOR="});
  EXPECT_EQ(rc, 2);  // no address: usage
  std::tie(rc, out) = Lodge({"keygen", "-o", dir_ + "/k"});
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(out.size(), 41u);  // 40 Z85 characters + newline
}

// `lodge list --watch` (kubectl get -w): the table again every 2 s, appended when stdout is
// not a terminal, so a job's transitions show as rows; the watch ends, exit 0, when its stdin
// pipe closes.
TEST_F(ClusterProcessTest, ListWatchRedrawsStateTransitionsAndEndsWhenStdinCloses) {
  Endpoints ep;
  auto coordinator = StartCoordinator(&ep, "watch");
  const std::string job = SubmitSong(ep);  // no worker yet: the job cannot finish
  Subprocess watch({LODGE_CLI_BIN, "list", "--watch", "--coordinator", ep.clients},
                   dir_ + "/watch_stderr.txt");
  auto row = watch.ReadLineStartingWith(job + " ", 20000);
  ASSERT_TRUE(row.has_value()) << watch.output();
  EXPECT_EQ(row->find("SUCCEEDED"), std::string::npos) << *row;
  auto w = StartWorker(ep, "w");
  bool succeeded = false;
  for (int i = 0; i < 30 && !succeeded; ++i) {
    row = watch.ReadLineStartingWith(job + " ", 20000);
    if (!row) break;
    succeeded = row->find(" SUCCEEDED ") != std::string::npos;
  }
  EXPECT_TRUE(succeeded) << watch.output();
  size_t headers = 0;
  std::istringstream lines(watch.output());
  for (std::string line; std::getline(lines, line);) headers += line.rfind("JOB ", 0) == 0;
  EXPECT_GE(headers, 2u) << "the table was not redrawn:\n" << watch.output();
  watch.CloseStdin();
  EXPECT_EQ(watch.Wait(10000), 0) << FileText(dir_ + "/watch_stderr.txt");
  EXPECT_EQ(FileText(dir_ + "/watch_stderr.txt"), "");
}

// The product executables with a random tiny bundle (`lodge convert --random --preset tiny`):
// `lodge submit` to lodge-coordinator with 1, 2 and 3 lodge-workers gives the bytes
// `lodge generate` writes for the same song, seed and flags.
TEST_F(ClusterProcessTest, ProductClusterMatchesLodgeGenerateByteForByte) {
  RealSong song;
  ASSERT_NO_FATAL_FAILURE(MakeRealSong(&song));
  for (int workers = 1; workers <= 3; ++workers) {
    SCOPED_TRACE(std::to_string(workers) + " worker(s)");
    Endpoints ep;
    auto coordinator =
        StartRealCoordinator(&ep, song, dir_ + "/real" + std::to_string(workers) + ".db",
                             dir_ + "/real-out", dir_ + "/real-coordinator.log");
    ASSERT_FALSE(ep.clients.empty());
    std::vector<std::unique_ptr<Subprocess>> procs;
    for (int i = 0; i < workers; ++i) {
      procs.push_back(StartRealWorker(ep, song, Numbered("r", i), dir_ + "/real-worker.log"));
    }
    const std::string got_dir = dir_ + "/got" + std::to_string(workers);
    ASSERT_FALSE(SubmitWaitGet(ep, song, got_dir).empty());
    ASSERT_NO_FATAL_FAILURE(ExpectGotMatchesGenerate(song, got_dir));
    StopCleanly(*coordinator, procs);
  }
}

// Keyframes and exports through both paths: `lodge generate --keyframes K --export bvh,joints`
// (the cluster code in-process) equals pipeline::Generate with the parsed keyframes, does not
// depend on --threads, and leaves no temp dir; `lodge submit --keyframes K` to lodge-coordinator
// + 2 lodge-workers, then `lodge get --export bvh,joints`, gives the same motion and BVH bytes,
// and with `submit --export bvh` the coordinator writes the same BVH into the job's directory.
TEST_F(ClusterProcessTest, KeyframedSubmitAndGetExportsMatchLodgeGenerate) {
  const std::string bundle = dir_ + "/tiny.safetensors";
  auto [rc, out] = Lodge({"convert", "--random", "--preset", "tiny", "-o", bundle});
  ASSERT_EQ(rc, 0) << out;
  const std::string features = dir_ + "/song1300.npy";
  const auto npy = FakeFeaturesNpy(1300, 3);
  ASSERT_TRUE(WriteFileAtomically(features, npy.data(), npy.size()).ok());
  const std::string keys = dir_ + "/keys.json";
  const std::string keys_json =
      R"({"keyframes": [{"frame": 10, "pose": "rest"}, {"time": 20.0, "pose": "rest"}]})";
  ASSERT_TRUE(WriteFileAtomically(keys, keys_json).ok());
  // The sampling flags generate and submit share (cli/sampling_flags.h), genre by name.
  const std::vector<std::string> flags = {"--steps", "2",       "--seed",      "9",
                                          "--genre", "Popping", "--soft",      "0.5",
                                          "--noise", "philox",  "--keyframes", keys};
  auto generate = [&](const std::string& out_dir, const std::vector<std::string>& extra) {
    std::vector<std::string> args = {"generate", "--features", features, "-m",
                                     bundle,     "-o",         out_dir};
    args.insert(args.end(), extra.begin(), extra.end());
    return Lodge(args);
  };
  std::vector<std::string> with_exports = flags;
  with_exports.insert(with_exports.end(), {"--export", "bvh,joints", "--threads", "2"});
  std::tie(rc, out) = generate(dir_ + "/gen2", with_exports);
  ASSERT_EQ(rc, 0) << out;
  auto expected = ReadFileBytes(dir_ + "/gen2/song1300.npy");
  ASSERT_TRUE(expected.ok()) << expected.status().ToString();
  for (const char* f :
       {"song1300.json", "song1300.bvh", "song1300_joints.npy", "song1300_joints.json"}) {
    EXPECT_TRUE(std::filesystem::exists(dir_ + "/gen2/" + f)) << f;
  }
  for (const auto& e : std::filesystem::directory_iterator(dir_ + "/gen2")) {
    EXPECT_EQ(e.path().filename().string().rfind(".lodge-generate-", 0), std::string::npos)
        << "temp dir left behind: " << e.path();
  }
  std::vector<std::string> one_thread = flags;
  one_thread.insert(one_thread.end(), {"--threads", "1"});
  std::tie(rc, out) = generate(dir_ + "/gen1", one_thread);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_EQ(*ReadFileBytes(dir_ + "/gen1/song1300.npy"), *expected)
      << "--threads changed the output";
  std::tie(rc, out) = generate(
      dir_ + "/gen_plain", {"--steps", "2", "--seed", "9", "--genre", "Popping", "--soft", "0.5"});
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(*ReadFileBytes(dir_ + "/gen_plain/song1300.npy"), *expected)
      << "the keyframes changed nothing";

  // The reference: pipeline::Generate with the same options.
  {
    auto model = pipeline::LodgeModel::Load(bundle);
    ASSERT_TRUE(model.ok()) << model.status().ToString();
    pipeline::GenerateOptions o;
    o.seed = 9;
    auto genre = pipeline::ParseGenre("Popping", (*model)->config().local.num_genres, "genre");
    ASSERT_TRUE(genre.ok()) << genre.status().ToString();
    o.genre = *genre;
    o.local_sampler.steps = 2;
    o.local_sampler.soft = 0.5f;
    o.global_sampler.steps = 2;
    auto k = pipeline::LoadKeyframes(keys, (*model)->config().pipeline.fps);
    ASSERT_TRUE(k.ok()) << k.status().ToString();
    o.keyframes = *k;
    auto feats = ReadNpy(features);
    ASSERT_TRUE(feats.ok());
    const std::vector<float> f = feats->ToFloat();
    auto single = pipeline::Generate(**model, f.data(), feats->shape[0],
                                     static_cast<int>(feats->shape[1]), o);
    ASSERT_TRUE(single.ok()) << single.status().ToString();
    EXPECT_EQ(
        SerializeNpy(MakeNpyFloat32({single->plan.output_frames, 139}, single->motion.data())),
        *expected)
        << "lodge generate differs from pipeline::Generate";
  }

  Endpoints ep;
  Subprocess coordinator(
      {LODGE_COORDINATOR_BIN, "--model", bundle, "--workers-bind", "tcp://127.0.0.1:*",
       "--clients-bind", "tcp://127.0.0.1:*", "--store", dir_ + "/keys.db", "--output-dir",
       dir_ + "/keys-out", "--heartbeat", std::to_string(kHeartbeatMs) + "ms"},
      dir_ + "/keys-coordinator.log");
  auto line = coordinator.ReadLineStartingWith("LISTENING ", 30000);
  ASSERT_TRUE(line.has_value());
  const auto w = line->find("workers="), c = line->find(" clients=");
  ep.workers = line->substr(w + 8, c - w - 8);
  ep.clients = line->substr(c + 9);
  std::vector<std::unique_ptr<Subprocess>> procs;
  for (int i = 0; i < 2; ++i) {
    procs.push_back(std::make_unique<Subprocess>(
        std::vector<std::string>{LODGE_WORKER_BIN, "--connect", ep.workers, "--model", bundle,
                                 "--heartbeat", std::to_string(kHeartbeatMs) + "ms", "--name",
                                 "k" + std::to_string(i)},
        dir_ + "/keys-worker.log"));
  }
  std::vector<std::string> submit = {"submit",   features,   "--coordinator",
                                     ep.clients, "--export", "bvh"};
  submit.insert(submit.end(), flags.begin(), flags.end());
  std::tie(rc, out) = Lodge(submit);
  ASSERT_EQ(rc, 0) << out;
  const std::string job = out.substr(0, out.find('\n'));
  std::tie(rc, out) = Lodge({"wait", job, "--coordinator", ep.clients});
  ASSERT_EQ(rc, 0) << out;
  std::tie(rc, out) = Lodge({"get", job, "-o", dir_ + "/got-keys", "--coordinator", ep.clients,
                             "--export", "bvh,joints", "--model", bundle});
  ASSERT_EQ(rc, 0) << out;
  EXPECT_EQ(*ReadFileBytes(dir_ + "/got-keys/song1300.npy"), *expected)
      << "keyframed cluster job differs";
  EXPECT_EQ(*ReadFileBytes(dir_ + "/got-keys/song1300.bvh"),
            *ReadFileBytes(dir_ + "/gen2/song1300.bvh"));
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/got-keys/song1300_joints.npy"));
  // One job record (docs/job-record.md): `lodge get` and `lodge generate` of the same job with
  // the same flags write the same <song>.json apart from "run" (program, job id, paths,
  // threads, timings).
  {
    auto gen_text = ReadFileString(dir_ + "/gen2/song1300.json");
    auto got_text = ReadFileString(dir_ + "/got-keys/song1300.json");
    ASSERT_TRUE(gen_text.ok() && got_text.ok());
    nlohmann::json gen = nlohmann::json::parse(*gen_text), got = nlohmann::json::parse(*got_text);
    EXPECT_EQ(gen["format_version"], 2);
    EXPECT_EQ(gen["run"]["by"], "lodge generate");
    EXPECT_TRUE(gen["run"]["job_id"].is_null());
    EXPECT_EQ(gen["run"]["threads"], 2);
    EXPECT_TRUE(gen["run"]["timings_s"]["local_stage"].is_number());
    EXPECT_EQ(got["run"]["by"], "lodge-coordinator");
    EXPECT_EQ(got["run"]["job_id"], job);
    EXPECT_EQ(gen["options"]["genre_name"], "Popping");
    EXPECT_EQ(gen["options"]["soft"], 0.5);
    EXPECT_EQ(gen["options"]["num_keyframes"], 2);
    EXPECT_EQ(gen["outputs"]["exports"], nlohmann::json({"bvh", "joints"}));
    gen.erase("run");
    got.erase("run");
    EXPECT_EQ(gen, got) << "generate:\n" << gen.dump(2) << "\nget:\n" << got.dump(2);
  }
  // `submit --export bvh`: the coordinator wrote it (and a sidecar) into the job's directory.
  EXPECT_EQ(*ReadFileBytes(dir_ + "/keys-out/" + job + "/song1300.bvh"),
            *ReadFileBytes(dir_ + "/gen2/song1300.bvh"));
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/keys-out/" + job + "/song1300.json"));
  // A keyframe file that does not parse is refused on the client (its message: the CLI test
  // cli.submit.bad_keyframes; a keyframe outside the song: ClusterPipelineTest).
  const std::string bad_keys = dir_ + "/bad_keys.json";
  ASSERT_TRUE(WriteFileAtomically(bad_keys, R"({"keyframes": [{"pose": "rest"}]})").ok());
  std::tie(rc, out) =
      Lodge({"submit", features, "--coordinator", ep.clients, "--keyframes", bad_keys});
  EXPECT_EQ(rc, 2);  // kExitUsage
  coordinator.Signal(SIGTERM);
  EXPECT_EQ(coordinator.Wait(10000), 0);
  for (auto& p : procs) {
    p->Signal(SIGTERM);
    EXPECT_EQ(p->Wait(10000), 0);
  }
}

}  // namespace
}  // namespace lodge::testing
