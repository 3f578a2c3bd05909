#include "common/motion_export/video.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include "common/base/file_util.h"
#include "common/base/logging.h"
#include "common/motion/fk.h"

extern char** environ;

namespace lodge::motion {
namespace {

// How much of ffmpeg's stderr an error quotes.
constexpr size_t kStderrTail = 1500;

std::string DurationText(int64_t frames) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", static_cast<double>(frames) / kMotionFps);
  return buf;
}

// The directory of `path` must exist and be writable.
Status CheckWritableParent(const std::string& path, const std::string& what) {
  std::filesystem::path p(path);
  std::filesystem::path dir = p.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec))
    return NotFoundError(what + " " + path + ": directory " + dir.string() + " does not exist");
  if (::access(dir.c_str(), W_OK) != 0)
    return ErrnoToStatus(errno,
                         what + " " + path + ": directory " + dir.string() + " is not writable");
  return OkStatus();
}

// Mode of the finished video / GIF (mkstemp creates 0600; the result is an ordinary file).
constexpr mode_t kOutputMode = 0644;

// A new, unique, empty file next to `path` ("<path>.tmp.XXXXXX"); ffmpeg overwrites it (-y).
StatusOr<std::string> MakeTmpFile(const std::string& path, mode_t mode) {
  std::string name = path + ".tmp.XXXXXX";
  const int fd = ::mkstemp(name.data());
  if (fd < 0) return ErrnoToStatus(errno, "creating a temporary file next to " + path);
  ::fchmod(fd, mode);
  ::close(fd);
  return name;
}

std::string ReadTail(const std::string& path) {
  auto s = ReadFileString(path);
  if (!s.ok()) return "";
  std::string t = *s;
  if (t.size() > kStderrTail) t = "..." + t.substr(t.size() - kStderrTail);
  while (!t.empty() && (t.back() == '\n' || t.back() == '\r')) t.pop_back();
  return t;
}

// Sends all bytes; false if the peer is gone.
bool SendAll(int fd, const uint8_t* data, size_t size) {
  while (size > 0) {
    const ssize_t n = ::send(fd, data, size, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= static_cast<size_t>(n);
  }
  return true;
}

}  // namespace

std::vector<std::string> FfmpegArguments(const RenderOptions& o, int64_t frames,
                                         const std::string& video_tmp, const std::string& gif_tmp) {
  const std::string size = std::to_string(o.scene.width) + "x" + std::to_string(o.scene.height);
  std::vector<std::string> a = {o.ffmpeg,     "-hide_banner",
                                "-nostdin",   "-loglevel",
                                "error",      "-y",
                                "-f",         "rawvideo",
                                "-pix_fmt",   "rgb24",
                                "-s",         size,
                                "-framerate", std::to_string(kMotionFps),
                                "-i",         "pipe:0"};
  const bool audio = !o.audio_path.empty();
  if (audio) a.insert(a.end(), {"-i", o.audio_path});
  a.insert(a.end(), {"-map", "0:v:0"});
  if (audio) a.insert(a.end(), {"-map", "1:a:0", "-af", "apad", "-c:a", "aac", "-b:a", "192k"});
  a.insert(a.end(), {"-c:v", "libx264", "-preset", "medium", "-crf", std::to_string(o.crf),
                     "-pix_fmt", "yuv420p", "-r", std::to_string(kMotionFps), "-movflags",
                     "+faststart", "-t", DurationText(frames), "-f", "mp4", video_tmp});
  if (!gif_tmp.empty()) {
    const std::string vf =
        "fps=" + std::to_string(o.gif_fps) + ",scale=" + std::to_string(o.gif_width) +
        ":-2:flags=lanczos,split[a][b];[a]palettegen=stats_mode=diff[p];[b][p]paletteuse";
    a.insert(a.end(), {"-map", "0:v:0", "-vf", vf, "-loop", "0", "-t", DurationText(frames), "-f",
                       "gif", gif_tmp});
  }
  return a;
}

Status RenderVideo(const Skeleton& skeleton, const Motion& motion, const std::string& output_path,
                   const RenderOptions& options) {
  const SceneOptions& so = options.scene;
  if (so.width < 16 || so.height < 16 || so.width % 2 || so.height % 2)
    return InvalidArgumentError("render: frame size must be even and at least 16x16, got " +
                                std::to_string(so.width) + "x" + std::to_string(so.height));
  LODGE_RETURN_IF_ERROR(ValidateMotion(motion.data.data(), motion.frames, "render motion"));
  LODGE_RETURN_IF_ERROR(CheckWritableParent(output_path, "video output"));
  if (!options.gif_path.empty())
    LODGE_RETURN_IF_ERROR(CheckWritableParent(options.gif_path, "GIF output"));
  if (!options.audio_path.empty()) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(options.audio_path, ec))
      return NotFoundError("song " + options.audio_path + ": no such file");
    if (::access(options.audio_path.c_str(), R_OK) != 0)
      return ErrnoToStatus(errno, "song " + options.audio_path);
  }

  std::string video_tmp, gif_tmp, log_path;
  auto cleanup = [&] {
    std::error_code ec;
    for (const std::string* p : {&video_tmp, &gif_tmp, &log_path})
      if (!p->empty()) std::filesystem::remove(*p, ec);
  };
  {
    auto v = MakeTmpFile(output_path, kOutputMode);
    if (!v.ok()) return v.status();
    video_tmp = *v;
    auto l = MakeTmpFile(output_path + ".ffmpeg-log", 0600);
    if (!l.ok()) {
      cleanup();
      return l.status();
    }
    log_path = *l;
    if (!options.gif_path.empty()) {
      auto g = MakeTmpFile(options.gif_path, kOutputMode);
      if (!g.ok()) {
        cleanup();
        return g.status();
      }
      gif_tmp = *g;
    }
  }
  const std::vector<std::string> args = FfmpegArguments(options, motion.frames, video_tmp, gif_tmp);
  GetLogger("motion")->debug("render: {} frames {}x{} -> {}", motion.frames, so.width, so.height,
                             output_path);

  int sv[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, sv) != 0) {
    cleanup();
    return ErrnoToStatus(errno, "render: socketpair");
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, sv[1], STDIN_FILENO);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, log_path.c_str(), O_WRONLY | O_TRUNC, 0600);
  std::vector<char*> argv;
  for (const auto& s : args) argv.push_back(const_cast<char*>(s.c_str()));
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, options.ffmpeg.c_str(), &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(sv[1]);
  if (rc != 0) {
    ::close(sv[0]);
    cleanup();
    // posix_spawnp searches PATH only for a name without '/'.
    if (rc == ENOENT && options.ffmpeg.find('/') != std::string::npos)
      return FailedPreconditionError("render: ffmpeg '" + options.ffmpeg + "' does not exist");
    if (rc == ENOENT)
      return FailedPreconditionError("render: '" + options.ffmpeg +
                                     "' not found on PATH; install the Debian package ffmpeg");
    return ErrnoToStatus(rc, "render: starting " + options.ffmpeg);
  }

  const FkResult fk = ForwardKinematics(skeleton, motion);
  SceneRenderer renderer(so, fk);
  std::vector<uint8_t> frame(static_cast<size_t>(so.width) * so.height * 3);
  bool pipe_ok = true;
  for (int64_t t = 0; t < motion.frames && pipe_ok; ++t) {
    renderer.RenderFrame(t, frame.data());
    pipe_ok = SendAll(sv[0], frame.data(), frame.size());
  }
  ::close(sv[0]);
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
  }
  const bool exited_ok = WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0;
  if (!pipe_ok || !exited_ok) {
    std::string why = WIFEXITED(wstatus) ? "exit status " + std::to_string(WEXITSTATUS(wstatus))
                                         : "killed by signal " + std::to_string(WTERMSIG(wstatus));
    const std::string tail = ReadTail(log_path);
    cleanup();
    return InternalError("render: ffmpeg failed (" + why + ") writing " + output_path +
                         (tail.empty() ? "" : ": " + tail));
  }
  std::error_code ec;
  std::filesystem::rename(video_tmp, output_path, ec);
  if (!ec && !gif_tmp.empty()) std::filesystem::rename(gif_tmp, options.gif_path, ec);
  if (ec) {
    cleanup();
    return InternalError("render: moving the result to " + output_path + ": " + ec.message());
  }
  std::filesystem::remove(log_path, ec);
  return OkStatus();
}

}  // namespace lodge::motion
