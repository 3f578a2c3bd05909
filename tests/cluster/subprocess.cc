#include "tests/cluster/subprocess.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>

extern char** environ;

namespace lodge::testing {
namespace {

int ElapsedMs(std::chrono::steady_clock::time_point start) {
  return static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                              std::chrono::steady_clock::now() - start)
                              .count());
}

int DecodeStatus(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

}  // namespace

Subprocess::Subprocess(std::vector<std::string> argv, const std::string& stderr_path,
                       std::vector<std::string> env) {
  int pipefd[2], infd[2];
  if (pipe2(pipefd, O_CLOEXEC) != 0) return;
  if (pipe2(infd, O_CLOEXEC) != 0) {
    close(pipefd[0]);
    close(pipefd[1]);
    return;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, pipefd[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, infd[0], STDIN_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, stderr_path.c_str(),
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) env_strings.emplace_back(*e);
  for (auto& e : env) env_strings.push_back(e);
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  if (posix_spawn(&pid_, args[0], &actions, nullptr, args.data(), envp.data()) != 0) pid_ = -1;
  posix_spawn_file_actions_destroy(&actions);
  close(pipefd[1]);
  close(infd[0]);
  out_fd_ = pipefd[0];
  in_fd_ = infd[1];
}

void Subprocess::CloseStdin() {
  if (in_fd_ >= 0) close(in_fd_);
  in_fd_ = -1;
}

Subprocess::~Subprocess() {
  if (pid_ > 0 && !exit_status_) {
    kill(pid_, SIGKILL);
    kill(pid_, SIGCONT);
    int st;
    waitpid(pid_, &st, 0);
  }
  if (out_fd_ >= 0) close(out_fd_);
  CloseStdin();
}

std::optional<std::string> Subprocess::ReadLineStartingWith(const std::string& prefix,
                                                            int timeout_ms) {
  const auto start = std::chrono::steady_clock::now();
  for (;;) {
    size_t nl;
    while ((nl = buffer_.find('\n')) != std::string::npos) {
      std::string line = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      if (line.rfind(prefix, 0) == 0) return line;
    }
    const int left = timeout_ms - ElapsedMs(start);
    if (left <= 0) return std::nullopt;
    pollfd p{out_fd_, POLLIN, 0};
    if (poll(&p, 1, left) <= 0) continue;
    char buf[4096];
    const ssize_t n = read(out_fd_, buf, sizeof buf);
    if (n <= 0) return std::nullopt;  // EOF
    buffer_.append(buf, static_cast<size_t>(n));
    seen_.append(buf, static_cast<size_t>(n));
  }
}

void Subprocess::Signal(int sig) {
  if (pid_ > 0 && !exit_status_) kill(pid_, sig);
}

int Subprocess::Wait(int timeout_ms) {
  if (exit_status_) return *exit_status_;
  // Drain stdout until EOF (the child closed it by exiting), with the deadline.
  const auto start = std::chrono::steady_clock::now();
  char buf[4096];
  for (;;) {
    const int left = timeout_ms - ElapsedMs(start);
    if (left <= 0) return -1;
    pollfd p{out_fd_, POLLIN, 0};
    if (poll(&p, 1, left) <= 0) continue;
    const ssize_t n = read(out_fd_, buf, sizeof buf);
    if (n <= 0) break;
    buffer_.append(buf, static_cast<size_t>(n));
    seen_.append(buf, static_cast<size_t>(n));
  }
  int st;
  if (waitpid(pid_, &st, 0) != pid_) return -1;
  exit_status_ = DecodeStatus(st);
  return *exit_status_;
}

std::pair<int, std::string> RunCommand(std::vector<std::string> argv, std::vector<std::string> env,
                                       int timeout_ms) {
  Subprocess p(std::move(argv), "/dev/null", std::move(env));
  const int status = p.Wait(timeout_ms);
  return {status, p.output()};
}

}  // namespace lodge::testing
