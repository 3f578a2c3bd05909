// Subprocess: spawns a test executable with its stdout on a pipe (read line by line with a
// poll() deadline, so tests wait on events, never sleep), its stderr in a log file and its
// stdin on a pipe that stays open until CloseStdin() (or the destructor).
#ifndef LODGE_TESTS_CLUSTER_SUBPROCESS_H_
#define LODGE_TESTS_CLUSTER_SUBPROCESS_H_

#include <sys/types.h>

#include <optional>
#include <string>
#include <vector>

namespace lodge::testing {

class Subprocess {
 public:
  // argv[0] is the executable path; env entries "K=V" are added to the environment.
  Subprocess(std::vector<std::string> argv, const std::string& stderr_path,
             std::vector<std::string> env = {});
  ~Subprocess();  // SIGKILLs and reaps if still running
  Subprocess(const Subprocess&) = delete;
  Subprocess& operator=(const Subprocess&) = delete;

  bool started() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  // The next stdout line starting with `prefix` (other lines are skipped), or nullopt at EOF or
  // after timeout_ms.
  std::optional<std::string> ReadLineStartingWith(const std::string& prefix, int timeout_ms);
  void Signal(int sig);
  // Closes the child's stdin (it reads end of file).
  void CloseStdin();
  // Waits for exit; returns the exit status (128 + signal if killed), or -1 after timeout_ms.
  int Wait(int timeout_ms);
  // Everything read from stdout so far.
  const std::string& output() const { return seen_; }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  int in_fd_ = -1;
  std::string buffer_, seen_;
  std::optional<int> exit_status_;
};

// Runs a command to completion; returns (exit status, stdout).
std::pair<int, std::string> RunCommand(std::vector<std::string> argv,
                                       std::vector<std::string> env = {}, int timeout_ms = 20000);

}  // namespace lodge::testing

#endif  // LODGE_TESTS_CLUSTER_SUBPROCESS_H_
