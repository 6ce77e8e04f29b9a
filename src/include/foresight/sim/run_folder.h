// A run owns its output folder (issue 12): one `foresight run` at a time holds it through a lock
// file, and a run removes every output a previous run left there before it simulates, so the
// folder never mixes two runs' files. Files that are not run outputs are never touched.
//
//   .foresight.lock   the PID of the run holding the folder (decimal, one line), flock(2)-locked
//                     while the run lasts and removed when it ends (also on error). A lock whose
//                     PID is not alive (kill(pid, 0) fails with ESRCH) is stale (a run that was
//                     killed) and is taken over with a warning on stderr.
//   known outputs     video.mp4, log.csv, predictions.csv, summary.json, scenario.yaml (run.h),
//                     timeline.png and report.html (the CLI's, from the others), and the
//                     temporary files their writers use: <name>.tmp.<pid> (WriteFileAtomically,
//                     plot_timeline.py) and video.mp4.tmp.<pid>.mp4 (VideoEncoder).
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace foresight::sim {

/// The file names a run writes into its folder (run.h).
inline constexpr std::array<const char*, 7> kRunOutputNames = {
    "video.mp4",     "log.csv",      "predictions.csv", "summary.json",
    "scenario.yaml", "timeline.png", "report.html"};
/// The lock file's name inside a run folder.
inline constexpr const char* kRunLockName = ".foresight.lock";

/// True if name is one of `outputs` or one of their writers' temporary files: <output>.tmp.<pid>
/// (WriteFileAtomically) and, for an .mp4 output, <output>.tmp.<pid>.mp4 (the encoders).
bool IsOutputName(const std::string& name, std::span<const char* const> outputs);
/// IsOutputName for a run's outputs (kRunOutputNames).
bool IsRunOutputName(const std::string& name);

/// Holds a run folder's lock from construction to destruction (or Release()). Move-only.
class RunFolderLock {
 public:
  /// Creates dir if missing and takes its lock.
  /// @throws InputError naming dir if another live process holds the folder ("in use by another
  /// foresight run (PID n)"), if dir is not a folder, or if the lock file cannot be written.
  explicit RunFolderLock(const std::filesystem::path& dir);
  ~RunFolderLock();
  RunFolderLock(const RunFolderLock&) = delete;
  RunFolderLock& operator=(const RunFolderLock&) = delete;
  RunFolderLock(RunFolderLock&& other) noexcept;
  RunFolderLock& operator=(RunFolderLock&&) = delete;

  /// Removes the lock file and unlocks; if this lock created the folder and it is now empty, the
  /// folder is removed too (a run that failed on its input leaves nothing). Idempotent.
  void Release() noexcept;

  const std::filesystem::path& lock_path() const { return lock_path_; }
  /// The PID of the stale lock taken over, if there was one.
  std::optional<long> taken_over_pid() const { return taken_over_pid_; }

 private:
  std::filesystem::path dir_;
  std::filesystem::path lock_path_;
  int fd_ = -1;
  bool created_dir_ = false;
  std::optional<long> taken_over_pid_;
};

/// Removes from dir every known output of a previous run (IsRunOutputName) and returns their
/// names, sorted. Other files and every sub-folder are left alone. Call with the folder's lock
/// held. @throws InputError naming a file that cannot be removed.
std::vector<std::string> RemovePreviousRunOutputs(const std::filesystem::path& dir);
/// The same for any set of outputs (`foresight compare`'s); `owner` names them in the error
/// ("a previous run's output").
std::vector<std::string> RemovePreviousOutputs(const std::filesystem::path& dir,
                                               std::span<const char* const> outputs,
                                               const std::string& owner);

}  // namespace foresight::sim
