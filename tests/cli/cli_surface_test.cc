// The `lodge` command line as a user meets it (issue #15): every subcommand's --help (grouped
// flags, allowed values listed, required flags marked, no source-file paths), global flags after
// the arguments, the old spelling of every renamed flag (a deprecation warning or a clear
// error), durations, error lines "lodge <cmd>: <what>" without status code names, and the
// motion warnings. The daemons (lodge-coordinator, lodge-worker) follow the same rules: time
// flags are durations, old spellings warn, errors read "lodge-worker: <what>". Each case pins
// the exit code (cli/command.h) and the message.
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/base/file_util.h"
#include "common/base/npy.h"
#include "tests/util/test_util.h"

namespace lodge {
namespace {

using ::lodge::testing::ScratchDir;
using ::lodge::testing::ShellQuote;
using ::lodge::testing::TestDataPath;

constexpr int kOk = 0, kFailure = 1, kUsage = 2, kUnavailable = 4;  // cli/command.h
// A port nothing listens on: the client's connect gives up after --request-timeout.
constexpr const char* kNoCoordinator = "tcp://127.0.0.1:1";

struct Result {
  int rc = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

// Runs `<binary> <args>` (each argument quoted) with stdout and stderr apart.
Result RunBinary(const std::string& binary, const std::vector<std::string>& args) {
  // A file of its own (mkstemp), not in the test's ScratchDir(), which the test itself uses.
  std::string err_path =
      (std::filesystem::temp_directory_path() / "lodge_cli_stderr_XXXXXX").string();
  const int fd = ::mkstemp(err_path.data());
  if (fd < 0) return Result{};
  ::close(fd);
  std::string cmd = ShellQuote(binary);
  for (const std::string& a : args) cmd.append(" ").append(ShellQuote(a));
  cmd += " 2>" + ShellQuote(err_path);
  Result out;
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return out;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.out.append(buf, n);
  const int status = ::pclose(p);
  out.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  auto err = ReadFileString(err_path);
  if (err.ok()) out.err = *err;
  std::filesystem::remove(err_path);
  return out;
}

Result Lodge(const std::vector<std::string>& args) { return RunBinary(LODGE_CLI_PATH, args); }

std::string Describe(const Result& r) {
  return "exit " + std::to_string(r.rc) + "\n--- stdout:\n" + r.out + "\n--- stderr:\n" + r.err;
}

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t p = text.find(what); p != std::string::npos; p = text.find(what, p + what.size()))
    ++n;
  return n;
}

// The subcommands `lodge --help` lists (lines "  name   description" under a heading).
std::vector<std::string> Subcommands(const std::string& help) {
  std::vector<std::string> out;
  std::istringstream lines(help);
  std::string line;
  bool in_commands = false;
  const std::regex row("^  ([a-z][a-z0-9-]*)( .*)?$");
  while (std::getline(lines, line)) {
    if (!line.empty() && line[0] != ' ')
      in_commands =
          line.find("work") != std::string::npos || line.find("Subcommands") != std::string::npos;
    std::smatch m;
    if (in_commands && std::regex_match(line, m, row)) out.push_back(m[1]);
  }
  return out;
}

TEST(CliHelp, TopLevelGroupsLocalAndClusterWork) {
  const Result r = Lodge({"--help"});
  ASSERT_EQ(r.rc, kOk) << Describe(r);
  const size_t local = r.out.find("Local work (this machine):");
  const size_t cluster = r.out.find("Cluster work (a lodge-coordinator):");
  ASSERT_NE(local, std::string::npos) << r.out;
  ASSERT_NE(cluster, std::string::npos) << r.out;
  for (const char* cmd : {"convert", "features", "generate", "export", "render"}) {
    const size_t at = r.out.find(std::string("\n  ") + cmd + " ");
    ASSERT_NE(at, std::string::npos) << cmd;
    EXPECT_TRUE(local < cluster ? (at > local && at < cluster) : at > local)
        << cmd << " is not under local work";
  }
  for (const char* cmd :
       {"submit", "status", "list", "workers", "cancel", "wait", "get", "keygen"}) {
    const size_t at = r.out.find(std::string("\n  ") + cmd + " ");
    ASSERT_NE(at, std::string::npos) << cmd;
    EXPECT_TRUE(cluster < local ? (at > cluster && at < local) : at > cluster)
        << cmd << " is not under cluster work";
  }
  EXPECT_NE(r.out.find("--log-level TEXT:{trace,debug,info,warn,error,off}"), std::string::npos)
      << r.out;
}

TEST(CliHelp, EverySubcommandHasGroupedFlagsAndNoSourcePaths) {
  const std::vector<std::string> commands = Subcommands(Lodge({"--help"}).out);
  ASSERT_GE(commands.size(), 13u);
  // A path into the source tree: "common/pipeline/keyframes.h", "cli/main.cc", ...
  const std::regex source_path(R"([A-Za-z_]+/[A-Za-z_/]+\.(h|cc|cpp|py)\b)");
  for (const std::string& cmd : commands) {
    const Result r = Lodge({cmd, "--help"});
    ASSERT_EQ(r.rc, kOk) << cmd << ": " << Describe(r);
    EXPECT_FALSE(std::regex_search(r.out, source_path))
        << cmd << " --help points into the source:\n"
        << r.out;
    // Flags sit in named groups, not in one "Options:" list (only -h and globals are there).
    int groups = 0;
    for (const char* g : {"\nInput:", "\nModel:", "\nSampling:", "\nOutputs:", "\nCluster:",
                          "\nAnalysis:", "\nOfficial checkpoints:"}) {
      groups += r.out.find(g) != std::string::npos;
    }
    EXPECT_GE(groups, 1) << cmd << " --help has no flag groups:\n" << r.out;
  }
}

TEST(CliHelp, AllowedValuesDefaultsAndRequiredAreShown) {
  const Result gen = Lodge({"generate", "--help"});
  ASSERT_EQ(gen.rc, kOk);
  for (const char* want :
       {"--sampler TEXT:{ddim,ddpm}=ddim", "--compat TEXT:{improved,official}=improved",
        "--noise TEXT:{philox,ctrnorm1}=philox", "--steps INT:INT in [1 - 1000]=50",
        "--soft FLOAT:FLOAT in [0 - 1]=1.0", "--up TEXT:{y,z}=y", "REQUIRED", "-m,--model",
        "--width", "--height", "\"keyframes\":", "Popping"}) {
    EXPECT_NE(gen.out.find(want), std::string::npos) << "generate --help lacks '" << want << "':\n"
                                                     << gen.out;
  }
  EXPECT_EQ(gen.out.find("--video-width"), std::string::npos) << "a deprecated spelling is shown";
  const Result sub = Lodge({"submit", "--help"});
  for (const char* want : {"--sampler TEXT:{ddim,ddpm}", "--genre TEXT:{Breaking,",
                           "--request-timeout DURATION=10s"}) {
    EXPECT_NE(sub.out.find(want), std::string::npos) << "submit --help lacks '" << want << "':\n"
                                                     << sub.out;
  }
  for (const char* cmd : {"export", "render", "get"}) {
    EXPECT_NE(Lodge({cmd, "--help"}).out.find("-m,--model"), std::string::npos)
        << cmd << " takes no -m";
  }
  const Result ex = Lodge({"export", "--help"});
  EXPECT_NE(ex.out.find("--format TEXT:{bvh,smplx-npz,joints} REQUIRED"), std::string::npos)
      << ex.out;
  EXPECT_NE(ex.out.find("Update Scene FPS"), std::string::npos) << ex.out;
  EXPECT_NE(Lodge({"list", "--help"})
                .out.find("--state TEXT:{queued,running,succeeded,failed,cancelled}"),
            std::string::npos);
}

// ---- global flags ----

TEST(CliGlobalFlags, LogLevelAfterTheSubcommandAndItsArguments) {
  // The issue's example: a global flag last. The parse succeeds; the command fails on its input.
  const std::string dir = ScratchDir();
  const Result r = Lodge({"generate", dir + "/missing.ogg", "-m", dir + "/m.safetensors", "-o",
                          dir + "/out", "--log-level", "debug"});
  EXPECT_EQ(r.rc, kFailure) << Describe(r);
  EXPECT_EQ(r.err.find("not expected"), std::string::npos) << Describe(r);
  EXPECT_NE(r.err.find("lodge generate: "), std::string::npos) << Describe(r);
  EXPECT_NE(r.err.find("missing.ogg"), std::string::npos) << Describe(r);
}

TEST(CliGlobalFlags, UnknownLogLevelIsAnError) {
  const Result r = Lodge({"list", "--log-level", "loud"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(r.err.find("lodge list: --log-level: loud not in {trace,debug,info,warn,error,off}"),
            std::string::npos)
      << Describe(r);
}

// ---- old spellings ----

TEST(CliOldSpellings, RenderAudioIsDeprecatedForSong) {
  const std::string dir = ScratchDir();
  const Result r = Lodge({"render", TestDataPath("motion/dance_104.npy"), "-o", dir + "/x.mp4",
                          "--audio", dir + "/song.wav", "--ffmpeg", "/nonexistent/bin/ffmpeg"});
  EXPECT_EQ(r.rc, kFailure) << Describe(r);
  EXPECT_NE(r.err.find("lodge render: warning: --audio is deprecated; use --song"),
            std::string::npos)
      << Describe(r);
  EXPECT_EQ(Count(r.err, "deprecated"), 1) << Describe(r);
  // The value went to --song: the missing song is what fails.
  EXPECT_NE(r.err.find("lodge render: song " + dir + "/song.wav: no such file"), std::string::npos)
      << Describe(r);
}

TEST(CliOldSpellings, AbsoluteFfmpegPathThatDoesNotExistIsReportedAsSuch) {
  const std::string dir = ScratchDir();
  const Result r = Lodge({"render", TestDataPath("motion/dance_104.npy"), "-o", dir + "/x.mp4",
                          "--ffmpeg", "/nonexistent/bin/ffmpeg"});
  EXPECT_EQ(r.rc, kFailure) << Describe(r);
  EXPECT_NE(r.err.find("lodge render: render: ffmpeg '/nonexistent/bin/ffmpeg' does not exist"),
            std::string::npos)
      << Describe(r);
  EXPECT_EQ(r.err.find("PATH"), std::string::npos) << Describe(r);
}

TEST(CliOldSpellings, GenerateVideoWidthIsDeprecatedForWidth) {
  const std::string dir = ScratchDir();
  const Result r = Lodge({"generate", dir + "/missing.ogg", "-m", dir + "/m.safetensors", "-o",
                          dir + "/out", "--video-width", "160", "--video-height", "90"});
  EXPECT_EQ(r.rc, kFailure) << Describe(r);
  EXPECT_NE(r.err.find("lodge generate: warning: --video-width is deprecated; use --width"),
            std::string::npos)
      << Describe(r);
  EXPECT_NE(r.err.find("lodge generate: warning: --video-height is deprecated; use --height"),
            std::string::npos)
      << Describe(r);
}

TEST(CliOldSpellings, FeaturesJsonPathNamesSidecar) {
  const std::string dir = ScratchDir();
  const Result r = Lodge({"features", TestDataPath("golden/features/audio/click120.wav"), "-o",
                          dir + "/f.npy", "--json", dir + "/f.json"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(r.err.find("lodge features: --json is a switch now (prints the sidecar JSON); write "
                       "the sidecar to a "
                       "path with --sidecar " +
                       dir + "/f.json"),
            std::string::npos)
      << Describe(r);
}

TEST(CliOldSpellings, TimeoutMsIsDeprecatedForRequestTimeout) {
  const Result r = Lodge({"list", "--coordinator", kNoCoordinator, "--timeout-ms", "300"});
  EXPECT_EQ(r.rc, kUnavailable) << Describe(r);
  EXPECT_NE(
      r.err.find("lodge list: warning: --timeout-ms is deprecated; use --request-timeout DURATION"),
      std::string::npos)
      << Describe(r);
}

TEST(CliOldSpellings, WaitTimeoutSIsDeprecatedForTimeout) {
  const Result r = Lodge({"wait", "j1", "--coordinator", kNoCoordinator, "--request-timeout",
                          "300ms", "--timeout-s", "1"});
  EXPECT_EQ(r.rc, kUnavailable) << Describe(r);
  EXPECT_NE(r.err.find("lodge wait: warning: --timeout-s is deprecated; use --timeout DURATION"),
            std::string::npos)
      << Describe(r);
}

TEST(CliOldSpellings, StatusWithoutIdPointsToList) {
  const Result r = Lodge({"status", "--coordinator", kNoCoordinator});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(r.err.find("lodge status: give one or more job ids (`lodge list` shows every job)"),
            std::string::npos)
      << Describe(r);
}

TEST(CliOldSpellings, NoiseDefaultIsNowPhilox) {
  const Result r =
      Lodge({"submit", "x.npy", "--coordinator", kNoCoordinator, "--noise", "default"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(r.err.find("lodge submit: --noise: default not in {philox,ctrnorm1}"),
            std::string::npos)
      << Describe(r);
}

// ---- one name, one meaning ----

TEST(CliNames, SubmitGenreTakesNamesAndIds) {
  const std::string features = TestDataPath("pipeline/features_300.npy");
  Result r = Lodge({"submit", features, "--coordinator", kNoCoordinator, "--request-timeout",
                    "300ms", "--genre", "Popping"});
  EXPECT_EQ(r.rc, kUnavailable) << Describe(r);  // accepted; then no coordinator
  r = Lodge({"submit", features, "--coordinator", kNoCoordinator, "--request-timeout", "300ms",
             "--genre", "3"});
  EXPECT_EQ(r.rc, kUnavailable) << Describe(r);
  r = Lodge({"submit", features, "--coordinator", kNoCoordinator, "--genre", "Polka"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(r.err.find("lodge submit: --genre: unknown genre 'Polka'"), std::string::npos)
      << Describe(r);
}

TEST(CliNames, DurationsNeedAUnit) {
  Result r = Lodge({"list", "--coordinator", kNoCoordinator, "--request-timeout", "300"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(r.err.find("lodge list: --request-timeout: expected a duration such as 30s, 500ms, 2m "
                       "or 1h, got '300'"),
            std::string::npos)
      << Describe(r);
  r = Lodge({"list", "--coordinator", kNoCoordinator, "--since", "2 days"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  r = Lodge({"list", "--coordinator", kNoCoordinator, "--request-timeout", "0.3s"});
  EXPECT_EQ(r.rc, kUnavailable) << Describe(r);
}

TEST(CliNames, ListStateIsValidated) {
  const Result r = Lodge({"list", "--coordinator", kNoCoordinator, "--state", "done"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(
      r.err.find("lodge list: --state: done not in {queued,running,succeeded,failed,cancelled}"),
      std::string::npos)
      << Describe(r);
}

// ---- messages ----

TEST(CliMessages, ErrorsNameTheCommandAndKeepCodeNamesOut) {
  const Result r =
      Lodge({"export", "/nonexistent/dance.npy", "--format", "bvh", "-o", ScratchDir() + "/x.bvh"});
  EXPECT_EQ(r.rc, kFailure) << Describe(r);
  EXPECT_EQ(r.err.rfind("lodge export: ", 0), 0u) << Describe(r);
  EXPECT_NE(r.err.find("/nonexistent/dance.npy"), std::string::npos) << Describe(r);
  EXPECT_EQ(r.err.find("NOT_FOUND"), std::string::npos) << Describe(r);
  // With --log-level debug the code name is in the log.
  const Result d = Lodge({"export", "/nonexistent/dance.npy", "--format", "bvh", "-o",
                          ScratchDir() + "/x.bvh", "--log-level", "debug"});
  EXPECT_NE(d.err.find("NOT_FOUND"), std::string::npos) << Describe(d);
}

TEST(CliMessages, ParseErrorsNameTheCommand) {
  const Result r =
      Lodge({"export", TestDataPath("motion/dance_104.npy"), "--format", "fbx", "-o", "x.fbx"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(r.err.find("lodge export: --format: fbx not in {bvh,smplx-npz,joints}"),
            std::string::npos)
      << Describe(r);
  EXPECT_NE(r.err.find("Run 'lodge export --help' for the flags."), std::string::npos)
      << Describe(r);
}

TEST(CliMessages, ShortLogPatternUnlessDebug) {
  const std::string dir = ScratchDir();
  const std::string motion = TestDataPath("motion/dance_104.npy");
  // No --skeleton / --model: one warning, in the short pattern.
  Result r = Lodge({"export", motion, "--format", "bvh", "-o", dir + "/a.bvh"});
  ASSERT_EQ(r.rc, kOk) << Describe(r);
  EXPECT_EQ(r.err.rfind("warning: no --skeleton or --model: using the ", 0), 0u) << Describe(r);
  EXPECT_EQ(Count(r.err, "warning:"), 1) << Describe(r);
  EXPECT_FALSE(std::regex_search(r.err, std::regex(R"(\[\d{4}-\d\d-\d\d )"))) << Describe(r);
  r = Lodge({"export", motion, "--format", "bvh", "-o", dir + "/b.bvh", "--log-level", "debug"});
  ASSERT_EQ(r.rc, kOk) << Describe(r);
  EXPECT_TRUE(
      std::regex_search(r.err, std::regex(R"(\[\d{4}-\d\d-\d\d [^\]]+\] \[cli\] \[warning\])")))
      << Describe(r);
}

TEST(CliMessages, AllZeroMotionIsWarnedAbout) {
  const std::string dir = ScratchDir();
  const std::vector<float> zeros(10 * 139, 0.0f);
  ASSERT_TRUE(WriteNpy(dir + "/zeros.npy", MakeNpyFloat32({10, 139}, zeros.data())).ok());
  const Result r =
      Lodge({"export", dir + "/zeros.npy", "--format", "joints", "-o", dir + "/z.npy"});
  EXPECT_EQ(r.rc, kOk) << Describe(r);
  EXPECT_NE(r.err.find("warning: " + dir + "/zeros.npy: the motion is all zeros"),
            std::string::npos)
      << Describe(r);
}

TEST(CliMessages, UntrainedBundleWarningIsPrintedOnce) {
  const std::string dir = ScratchDir();
  Result r = Lodge({"convert", "--random", "--preset", "tiny", "-o", dir + "/tiny.safetensors"});
  ASSERT_EQ(r.rc, kOk) << Describe(r);
  r = Lodge({"generate", "--features", TestDataPath("pipeline/features_300.npy"), "-m",
             dir + "/tiny.safetensors", "--steps", "2", "-o", dir + "/out", "--export", "bvh"});
  ASSERT_EQ(r.rc, kOk) << Describe(r);
  EXPECT_EQ(Count(r.err, "UNTRAINED"), 1) << Describe(r);
  // The bundle has no skeleton: one warning saying so, not also "no --skeleton or --model".
  EXPECT_EQ(Count(r.err, "the bundle has no skeleton.rest_joints; using the default"), 1)
      << Describe(r);
  EXPECT_EQ(Count(r.err, "no --skeleton or --model"), 0) << Describe(r);
}

// ---- the daemons: lodge-coordinator and lodge-worker ----

struct Daemon {
  const char* name;  // as it prints itself
  const char* path;
  // The required flags, with a model that does not exist: a run that parses its flags fails
  // loading the model (exit 1), before anything listens or connects.
  std::vector<std::string> base;
};

std::vector<Daemon> Daemons(const std::string& dir) {
  return {{"lodge-coordinator",
           LODGE_COORDINATOR_PATH,
           {"--model", "/nonexistent/m.safetensors", "--store", ":memory:", "--output-dir",
            dir + "/out", "--workers-bind", "tcp://127.0.0.1:*", "--clients-bind",
            "tcp://127.0.0.1:*"}},
          {"lodge-worker",
           LODGE_WORKER_PATH,
           {"--connect", kNoCoordinator, "--model", "/nonexistent/m.safetensors"}}};
}

Result RunDaemon(const Daemon& d, const std::vector<std::string>& extra) {
  std::vector<std::string> args = d.base;
  args.insert(args.end(), extra.begin(), extra.end());
  return RunBinary(d.path, args);
}

struct TimeFlag {
  const char* daemon;
  const char* flag;      // the DURATION flag
  const char* shown;     // as --help shows it, with the default
  const char* old_flag;  // the old spelling, a number in ms or s
  const char* old_unit;  // "ms" or "s"
};
// Defaults: transport::kDefaultHeartbeatMs, kDefaultReconnectInitialMs, kDefaultReconnectMaxMs;
// SchedulerOptions::segment_deadline, numerics_wait.
constexpr TimeFlag kTimeFlags[] = {
    {"lodge-coordinator", "--heartbeat", "--heartbeat DURATION=1s", "--heartbeat-ms", "ms"},
    {"lodge-coordinator", "--segment-deadline", "--segment-deadline DURATION=30m",
     "--segment-deadline-s", "s"},
    {"lodge-coordinator", "--numerics-wait", "--numerics-wait DURATION=1m", "--numerics-wait-s",
     "s"},
    {"lodge-worker", "--heartbeat", "--heartbeat DURATION=1s", "--heartbeat-ms", "ms"},
    {"lodge-worker", "--reconnect", "--reconnect DURATION=1s", "--reconnect-ms", "ms"},
    {"lodge-worker", "--reconnect-max", "--reconnect-max DURATION=32s", "--reconnect-max-ms", "ms"},
};

const Daemon& Find(const std::vector<Daemon>& daemons, const std::string& name) {
  for (const Daemon& d : daemons)
    if (d.name == name) return d;
  ADD_FAILURE() << "no daemon " << name;
  return daemons.front();
}

TEST(DaemonHelp, TimeFlagsAreDurationsWithDefaultsAndNoOldSpellings) {
  const std::vector<Daemon> daemons = Daemons(ScratchDir());
  // An old unit-suffixed time flag: "--heartbeat-ms", "--segment-deadline-s".
  const std::regex old_time_flag(R"(--[a-z-]+-(ms|s)\b)");
  const std::regex source_path(R"([A-Za-z_]+/[A-Za-z_/]+\.(h|cc|cpp|py)\b)");
  for (const Daemon& d : daemons) {
    const Result r = RunBinary(d.path, {"--help"});
    ASSERT_EQ(r.rc, kOk) << d.name << ": " << Describe(r);
    EXPECT_NE(r.out.find(std::string("Usage: ") + d.name + " "), std::string::npos) << r.out;
    EXPECT_FALSE(std::regex_search(r.out, old_time_flag)) << d.name << " --help:\n" << r.out;
    EXPECT_FALSE(std::regex_search(r.out, source_path)) << d.name << " --help:\n" << r.out;
    for (const TimeFlag& f : kTimeFlags) {
      if (f.daemon != std::string(d.name)) continue;
      EXPECT_NE(r.out.find(f.shown), std::string::npos)
          << d.name << " --help lacks '" << f.shown << "':\n"
          << r.out;
    }
  }
}

TEST(DaemonFlags, DurationsAreAcceptedInAnyUnit) {
  const std::vector<Daemon> daemons = Daemons(ScratchDir());
  Result r = RunDaemon(Find(daemons, "lodge-coordinator"),
                       {"--heartbeat", "250ms", "--segment-deadline", "1.5h", "--numerics-wait",
                        "30s", "--keep-finished", "7d"});
  // Parsed: what fails is the model.
  EXPECT_EQ(r.rc, kFailure) << Describe(r);
  EXPECT_NE(r.err.find("lodge-coordinator: --model /nonexistent/m.safetensors: "),
            std::string::npos)
      << Describe(r);
  r = RunDaemon(Find(daemons, "lodge-worker"),
                {"--heartbeat", "2s", "--reconnect", "500ms", "--reconnect-max", "1m"});
  EXPECT_EQ(r.rc, kFailure) << Describe(r);
  EXPECT_NE(r.err.find("lodge-worker: --model /nonexistent/m.safetensors: "), std::string::npos)
      << Describe(r);
  EXPECT_EQ(Count(r.err, "warning"), 0) << Describe(r);
}

TEST(DaemonFlags, BadDurationsAreUsageErrorsNamingTheFlag) {
  const std::vector<Daemon> daemons = Daemons(ScratchDir());
  struct Bad {
    const char* value;
    const char* says;
  };
  const Bad bad[] = {
      {"0", "expected a duration above zero such as 1s, got '0'"},
      {"0.1ms", "expected a duration above zero such as 1s, got '0.1ms'"},
      {"-2s", "expected a duration such as 30s, 500ms, 2m or 1h, got '-2s'"},
      {"30", "expected a duration such as 30s, 500ms, 2m or 1h, got '30'"},
      {"soon", "expected a duration such as 30s, 500ms, 2m or 1h, got 'soon'"},
      {"31d", "at most 30d, got '31d'"},
  };
  for (const TimeFlag& f : kTimeFlags) {
    const Daemon& d = Find(daemons, f.daemon);
    for (const Bad& b : bad) {
      const Result r = RunDaemon(d, {f.flag, b.value});
      EXPECT_EQ(r.rc, kUsage) << d.name << " " << f.flag << " " << b.value << ": " << Describe(r);
      EXPECT_NE(r.err.find(std::string(d.name) + ": " + f.flag + ": " + b.says), std::string::npos)
          << d.name << " " << f.flag << " " << b.value << ": " << Describe(r);
      EXPECT_NE(r.err.find(std::string("Run '") + d.name + " --help' for the flags."),
                std::string::npos)
          << Describe(r);
    }
  }
}

TEST(DaemonOldSpellings, WarnOnceNamingTheNewFlagAndKeepTheirUnit) {
  const std::vector<Daemon> daemons = Daemons(ScratchDir());
  for (const TimeFlag& f : kTimeFlags) {
    const Daemon& d = Find(daemons, f.daemon);
    const std::string warning = std::string(d.name) + ": warning: " + f.old_flag +
                                " is deprecated; use " + f.flag + " DURATION";
    // Accepted: the run goes on to the model.
    Result r = RunDaemon(d, {f.old_flag, "1500"});
    EXPECT_EQ(r.rc, kFailure) << f.old_flag << ": " << Describe(r);
    EXPECT_NE(r.err.find(warning), std::string::npos) << Describe(r);
    EXPECT_EQ(Count(r.err, "deprecated"), 1) << Describe(r);
    // The old unit still holds: 3e6 is 50 min in ms but 34.7 days in s, above the 30-day cap.
    r = RunDaemon(d, {f.old_flag, "3000000"});
    if (f.old_unit == std::string("s")) {
      EXPECT_EQ(r.rc, kUsage) << f.old_flag << ": " << Describe(r);
      EXPECT_NE(
          r.err.find(std::string(d.name) + ": " + f.old_flag + ": at most 30d, got " + "'3000000'"),
          std::string::npos)
          << Describe(r);
    } else {
      EXPECT_EQ(r.rc, kFailure) << f.old_flag << ": " << Describe(r);
    }
    // Validated as before: zero, negative and non-numbers are usage errors naming the flag.
    for (const char* v : {"0", "-5", "1s"}) {
      r = RunDaemon(d, {f.old_flag, v});
      EXPECT_EQ(r.rc, kUsage) << f.old_flag << " " << v << ": " << Describe(r);
      EXPECT_NE(r.err.find(std::string(d.name) + ": " + f.old_flag +
                           ": expected a number above zero, got '" + v + "'"),
                std::string::npos)
          << Describe(r);
    }
  }
}

TEST(DaemonMessages, ErrorsNameTheDaemonAndKeepCodeNamesOut) {
  const std::vector<Daemon> daemons = Daemons(ScratchDir());
  for (const Daemon& d : daemons) {
    Result r = RunDaemon(d, {});
    EXPECT_EQ(r.rc, kFailure) << Describe(r);
    EXPECT_NE(r.err.find(std::string(d.name) + ": --model /nonexistent/m.safetensors: "),
              std::string::npos)
        << Describe(r);
    EXPECT_EQ(r.err.find("NOT_FOUND"), std::string::npos) << Describe(r);
    // With --log-level debug the code name is in the log.
    r = RunDaemon(d, {"--log-level", "debug"});
    EXPECT_EQ(r.rc, kFailure) << Describe(r);
    EXPECT_NE(r.err.find("NOT_FOUND"), std::string::npos) << Describe(r);
  }
  // A flag error before the model: the flag and the value, no code name.
  const Result r = RunBinary(LODGE_COORDINATOR_PATH,
                             {"--model", "/nonexistent/m.safetensors", "--metrics-bind", "nope"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_EQ(r.err.rfind("lodge-coordinator: --metrics-bind nope: expected HOST:PORT", 0), 0u)
      << Describe(r);
  EXPECT_EQ(r.err.find("INVALID_ARGUMENT"), std::string::npos) << Describe(r);
}

// READY carries the name in a protobuf string; a name that is not UTF-8 made the coordinator
// refuse every READY as malformed while the worker kept reconnecting. Now a usage error.
TEST(DaemonFlags, AWorkerNameThatIsNotUtf8IsAUsageError) {
  const Daemon worker = Daemons(ScratchDir())[1];
  const Result r = RunDaemon(worker, {"--name", "caf\xE9"});
  EXPECT_EQ(r.rc, kUsage) << Describe(r);
  EXPECT_NE(r.err.find("lodge-worker: --name \"caf\xEF\xBF\xBD\" is not valid UTF-8"),
            std::string::npos)
      << Describe(r);
}

}  // namespace
}  // namespace lodge
