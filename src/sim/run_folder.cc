// Implementation of foresight/sim/run_folder.h.
#include "foresight/sim/run_folder.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string_view>
#include <system_error>

#include "foresight/predictor/error.h"

namespace foresight::sim {
namespace {

bool AllDigits(std::string_view s) {
  return !s.empty() && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

/// The PID written in an open lock file (nullopt if it holds none).
std::optional<long> ReadPid(int fd) {
  char buf[32] = {};
  const ssize_t n = ::pread(fd, buf, sizeof(buf) - 1, 0);
  if (n <= 0) return std::nullopt;
  char* end = nullptr;
  const long pid = std::strtol(buf, &end, 10);
  if (end == buf || pid <= 0) return std::nullopt;
  return pid;
}

/// kill(pid, 0): the process exists (EPERM: it exists but belongs to another user).
bool IsAlive(long pid) { return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM; }

[[noreturn]] void ThrowInUse(const std::filesystem::path& dir, std::optional<long> pid) {
  const std::string who = pid ? "PID " + std::to_string(*pid) : std::string("PID unknown");
  throw InputError(dir, 0,
                   "folder in use by another foresight run (" + who + ", lock file " +
                       kRunLockName + "); wait for it to end or choose another --out" +
                       (pid ? " (remove the lock file only if PID " + std::to_string(*pid) +
                                  " is not a foresight run)"
                            : std::string()));
}

}  // namespace

bool IsOutputName(const std::string& name, std::span<const char* const> outputs) {
  for (const char* output : outputs) {
    const std::string_view o(output);
    if (name == o) return true;
    // <output>.tmp.<pid> (WriteFileAtomically)
    const std::string tmp = std::string(o) + ".tmp.";
    if (name.size() > tmp.size() && name.compare(0, tmp.size(), tmp) == 0) {
      std::string_view rest = std::string_view(name).substr(tmp.size());
      if (AllDigits(rest)) return true;
      // <output>.tmp.<pid>.mp4 (the video encoders keep the extension for ffmpeg)
      if (o.ends_with(".mp4") && rest.size() > 4 && rest.substr(rest.size() - 4) == ".mp4" &&
          AllDigits(rest.substr(0, rest.size() - 4))) {
        return true;
      }
    }
  }
  return false;
}

bool IsRunOutputName(const std::string& name) { return IsOutputName(name, kRunOutputNames); }

RunFolderLock::RunFolderLock(const std::filesystem::path& dir)
    : dir_(dir), lock_path_(dir / kRunLockName) {
  std::error_code ec;
  if (std::filesystem::exists(dir, ec) && !std::filesystem::is_directory(dir, ec)) {
    throw InputError(dir, 0, "not a folder (--out names the folder a run writes into)");
  }
  created_dir_ = std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir, 0, "cannot create the folder: " + ec.message());
  // flock makes taking the lock atomic; the PID inside says who holds it. A holder unlinks the
  // file before it unlocks, so a waiter that locked an unlinked file sees another inode at the
  // path and tries again.
  for (int attempt = 0; attempt < 8; ++attempt) {
    const int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      const std::string why = std::strerror(errno);
      Release();
      throw InputError(dir, 0,
                       std::string("cannot create the lock file ") + kRunLockName + ": " + why);
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int saved = errno;
      const std::optional<long> pid = ReadPid(fd);
      ::close(fd);
      if (saved == EWOULDBLOCK) ThrowInUse(dir, pid);
      throw InputError(lock_path_, 0, std::string("cannot lock: ") + std::strerror(saved));
    }
    struct stat held {
    }, at_path{};
    if (::fstat(fd, &held) != 0 || ::stat(lock_path_.c_str(), &at_path) != 0 ||
        held.st_ino != at_path.st_ino || held.st_dev != at_path.st_dev) {
      ::close(fd);
      continue;
    }
    const std::optional<long> pid = ReadPid(fd);
    if (pid && *pid != static_cast<long>(::getpid())) {
      if (IsAlive(*pid)) {
        ::close(fd);  // not ours: leave the file alone
        ThrowInUse(dir, pid);
      }
      taken_over_pid_ = pid;
      std::fprintf(stderr,
                   "warning: %s: taking over the stale lock of PID %ld, which is no longer "
                   "running (a run that was killed?)\n",
                   dir.string().c_str(), *pid);
    }
    const std::string content = std::to_string(static_cast<long>(::getpid())) + "\n";
    if (::ftruncate(fd, 0) != 0 ||
        ::pwrite(fd, content.data(), content.size(), 0) != static_cast<ssize_t>(content.size())) {
      const std::string why = std::strerror(errno);
      ::unlink(lock_path_.c_str());
      ::close(fd);
      Release();
      throw InputError(lock_path_, 0, "cannot write the lock file: " + why);
    }
    fd_ = fd;
    return;
  }
  throw InputError(lock_path_, 0, "cannot take the lock (it keeps changing hands)");
}

RunFolderLock::RunFolderLock(RunFolderLock&& other) noexcept
    : dir_(std::move(other.dir_)),
      lock_path_(std::move(other.lock_path_)),
      fd_(other.fd_),
      created_dir_(other.created_dir_),
      taken_over_pid_(other.taken_over_pid_) {
  other.fd_ = -1;
  other.created_dir_ = false;
}

RunFolderLock::~RunFolderLock() { Release(); }

void RunFolderLock::Release() noexcept {
  if (fd_ >= 0) {
    ::unlink(lock_path_.c_str());  // before unlocking (see the constructor)
    ::close(fd_);
    fd_ = -1;
  }
  if (created_dir_) {
    created_dir_ = false;
    std::error_code ec;
    if (std::filesystem::is_empty(dir_, ec) && !ec) std::filesystem::remove(dir_, ec);
  }
}

std::vector<std::string> RemovePreviousRunOutputs(const std::filesystem::path& dir) {
  return RemovePreviousOutputs(dir, kRunOutputNames, "a previous run's output");
}

std::vector<std::string> RemovePreviousOutputs(const std::filesystem::path& dir,
                                               std::span<const char* const> outputs,
                                               const std::string& owner) {
  std::vector<std::string> removed;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (!IsOutputName(name, outputs)) continue;
    std::error_code type_ec;
    if (entry.symlink_status(type_ec).type() == std::filesystem::file_type::directory) continue;
    std::error_code remove_ec;
    std::filesystem::remove(entry.path(), remove_ec);
    if (remove_ec) {
      throw InputError(entry.path(), 0, "cannot remove " + owner + ": " + remove_ec.message());
    }
    removed.push_back(name);
  }
  if (ec) throw InputError(dir, 0, "cannot list the folder: " + ec.message());
  std::sort(removed.begin(), removed.end());
  return removed;
}

}  // namespace foresight::sim
