// ffmpeg child process (video.h).
#include "foresight/sim/video.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

extern char** environ;

namespace foresight::sim {

bool VideoOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "VideoOptions::" + message;
    return false;
  };
  if (width < 16 || height < 16 || width % 2 != 0 || height % 2 != 0) {
    return fail("size " + std::to_string(width) + "x" + std::to_string(height) +
                " must be even and >= 16 (yuv420p)");
  }
  if (!(fps > 0 && fps <= 240)) return fail("fps = " + std::to_string(fps) + "; not in (0, 240]");
  if (ffmpeg.empty()) return fail("ffmpeg is empty");
  if (crf < 0 || crf > 51) return fail("crf not in [0, 51]");
  return true;
}

std::unique_ptr<VideoEncoder> VideoEncoder::Start(const std::filesystem::path& path,
                                                  const VideoOptions& options, std::string* error) {
  if (!options.IsValid(error)) return nullptr;
  signal(SIGPIPE, SIG_IGN);
  std::unique_ptr<VideoEncoder> encoder(new VideoEncoder());
  encoder->path_ = path;
  encoder->options_ = options;
  encoder->temp_path_ = path;
  encoder->temp_path_ += ".tmp." + std::to_string(getpid()) + ".mp4";
  int fds[2];
  if (pipe(fds) != 0) {
    *error = std::string("pipe() failed: ") + std::strerror(errno);
    return nullptr;
  }
  fcntl(fds[1], F_SETFD, FD_CLOEXEC);
  const std::string size = std::to_string(options.width) + "x" + std::to_string(options.height);
  const std::string fps = std::to_string(options.fps);
  const std::string crf = std::to_string(options.crf);
  const std::string out = encoder->temp_path_.string();
  // -xerror: without it, ffmpeg exits 0 after failing to write the trailer (disk full), leaving
  // a truncated MP4 that Finish() would rename into place.
  std::vector<std::string> args = {
      options.ffmpeg, "-nostdin",  "-xerror",      "-y",     "-loglevel", "error",
      "-f",           "rawvideo",  "-pix_fmt",     "rgb24",  "-s",        size,
      "-r",           fps,         "-i",           "pipe:0", "-an",       "-c:v",
      "libx264",      "-preset",   options.preset, "-crf",   crf,         "-pix_fmt",
      "yuv420p",      "-movflags", "+faststart",   "-f",     "mp4",       out};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[0], STDIN_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[0]);
  // Its own process group: a Ctrl-C at the terminal reaches only us, and we close the video
  // cleanly with the frames rendered so far.
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attributes, 0);
  pid_t pid = -1;
  const int rc =
      posix_spawnp(&pid, options.ffmpeg.c_str(), &actions, &attributes, argv.data(), environ);
  posix_spawnattr_destroy(&attributes);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[0]);
  if (rc != 0) {
    close(fds[1]);
    *error = "cannot start '" + options.ffmpeg + "' (" + std::strerror(rc) +
             "): is ffmpeg installed and on PATH? (Debian: apt-get install ffmpeg)";
    return nullptr;
  }
  encoder->pid_ = pid;
  encoder->fd_ = fds[1];
  return encoder;
}

VideoEncoder::~VideoEncoder() {
  if (finished_) return;
  if (fd_ >= 0) close(fd_);
  if (pid_ > 0) {
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
  }
  std::error_code ignored;
  std::filesystem::remove(temp_path_, ignored);
}

bool VideoEncoder::WriteFrame(const unsigned char* rgb, std::string* error) {
  if (finished_ || fd_ < 0) {
    *error = "video encoder is closed";
    return false;
  }
  size_t remaining = static_cast<size_t>(options_.width) * options_.height * 3;
  const unsigned char* p = rgb;
  while (remaining > 0) {
    const ssize_t n = write(fd_, p, remaining);
    if (n < 0) {
      if (errno == EINTR) continue;
      *error = std::string("ffmpeg stopped accepting frames (") + std::strerror(errno) + ")";
      return false;
    }
    p += n;
    remaining -= static_cast<size_t>(n);
  }
  ++frames_written_;
  return true;
}

bool VideoEncoder::Finish(std::string* error) {
  if (finished_) return true;
  finished_ = true;
  close(fd_);
  fd_ = -1;
  int status = 0;
  while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
  }
  pid_ = -1;
  std::error_code ec;
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    *error = "ffmpeg failed (" +
             (WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                                : std::string("killed by a signal")) +
             "); no video written";
    std::filesystem::remove(temp_path_, ec);
    return false;
  }
  std::filesystem::rename(temp_path_, path_, ec);
  if (ec) {
    *error = "cannot rename " + temp_path_.string() + " to " + path_.string() + ": " + ec.message();
    return false;
  }
  return true;
}

}  // namespace foresight::sim
