// Faults in the environment (issue 12), through the real executable:
// - SIGINT and SIGTERM during a run: the outputs are written with "complete": false and the exit
//   code is 130 / 143; during training: no file under the model's name and no temporary left;
// - a full disk (a size-capped tmpfs) and a read-only output folder: exit 2 naming the file, and
//   none of the run's outputs left behind (no truncated video, no scenario.yaml without its
//   summary). The file systems are mounted in a private mount namespace (`unshare -rm`), so a
//   crashed test leaves no mount behind; skipped where the machine cannot make one;
// - a clip that changes or disappears between `validate` and `run`: exit 2 naming the file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "cli_test_util.h"

namespace foresight {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::Quote;
using testing::ReadBytes;
using testing::RunForesight;

/// Starts `foresight ARGS` in the background with stdout and stderr in log; returns its PID.
pid_t Spawn(const std::string& args, const fs::path& log) {
  std::string command = "exec ";
  command += Quote(testing::BinaryDir() / "foresight");
  command += " " + args + " >" + Quote(log) + " 2>&1";
  const pid_t pid = fork();
  if (pid == 0) {
    execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

/// Waits until `text` appears in the file while the process runs. False if the process ended
/// first (or after 10 minutes, a hang guard only).
bool WaitForText(pid_t pid, const fs::path& file, const std::string& text) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(10);
  while (std::chrono::steady_clock::now() < give_up) {
    if (ReadBytes(file).find(text) != std::string::npos) return true;
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

/// The exit code of pid, or 128 + the signal that killed it.
int WaitExit(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  return WIFSIGNALED(status) ? 128 + WTERMSIG(status) : -1;
}

/// The smoke scenario lengthened to 45 s (with its video, so that it runs for seconds).
fs::path LongScenario(const fs::path& dir) {
  std::string yaml = ReadBytes(testing::SourceDir() / "scenarios/smoke.yaml");
  const std::string from = "duration: 3.0";
  const auto at = yaml.find(from);
  EXPECT_NE(at, std::string::npos);
  if (at != std::string::npos) yaml.replace(at, from.size(), "duration: 45.0");
  const fs::path path = dir / "long.yaml";
  std::ofstream(path) << yaml;
  return path;
}

class StopSignalTest : public ::testing::TestWithParam<int> {};

TEST_P(StopSignalTest, RunWritesIncompleteOutputs) {
  const int signal = GetParam();
  const fs::path scratch = testing::ScratchDir();
  const fs::path out = scratch / "run";
  const pid_t pid = Spawn("run " + Quote(LongScenario(scratch)) + " --out " + Quote(out) +
                              testing::DataFlag() + " --no-predictor --controller reactive",
                          scratch / "run.log");
  // The progress line comes once a second of simulating has passed: mid-run.
  ASSERT_TRUE(WaitForText(pid, scratch / "run.log", "[run smoke] t ="))
      << ReadBytes(scratch / "run.log");
  ASSERT_EQ(kill(pid, signal), 0);
  EXPECT_EQ(WaitExit(pid), 128 + signal) << ReadBytes(scratch / "run.log");
  const nlohmann::json summary = testing::LoadJson(out / "summary.json");
  EXPECT_EQ(summary["complete"], false);
  EXPECT_EQ(summary["error"], "interrupted");
  const double t_end = summary["t_end"];
  EXPECT_GT(t_end, 0.0);
  EXPECT_LT(t_end, 45.0);
  // The log and the video hold what was simulated, no more.
  std::ifstream log(out / "log.csv");
  int rows = -1;  // the header
  for (std::string line; std::getline(log, line);) ++rows;
  EXPECT_GT(rows, 0);
  EXPECT_LT(rows, 45 * 25);
  EXPECT_TRUE(fs::exists(out / "video.mp4"));
  EXPECT_FALSE(fs::exists(out / ".foresight.lock"));
  EXPECT_THAT(ReadBytes(scratch / "run.log"), HasSubstr("INCOMPLETE"));
}

TEST_P(StopSignalTest, TrainLeavesNoModelFile) {
  const int signal = GetParam();
  const fs::path scratch = testing::ScratchDir();
  const fs::path model = scratch / "m.fsgp";
  const pid_t pid = Spawn("train" + testing::DataFlag() +
                              " --subjects S1 --actions walking --epochs 500 --minibatch 256 "
                              "--inducing 8 --val-from train --out " +
                              Quote(model),
                          scratch / "train.log");
  ASSERT_TRUE(WaitForText(pid, scratch / "train.log", "epoch   1"))
      << ReadBytes(scratch / "train.log");
  ASSERT_EQ(kill(pid, signal), 0);
  EXPECT_EQ(WaitExit(pid), 128 + signal);
  EXPECT_THAT(ReadBytes(scratch / "train.log"), HasSubstr("train: interrupted; no model file"));
  for (const auto& entry : fs::directory_iterator(scratch)) {
    EXPECT_THAT(entry.path().filename().string(), Not(HasSubstr("m.fsgp")));
  }
}

INSTANTIATE_TEST_SUITE_P(Signals, StopSignalTest, ::testing::Values(SIGINT, SIGTERM),
                         [](const auto& info) { return info.param == SIGINT ? "Int" : "Term"; });

/// True where this process can make a private mount namespace with its own tmpfs.
bool CanMountTmpfs(const fs::path& scratch) {
  const std::string command = "unshare -rm sh -c 'mount -t tmpfs -o size=64k tmpfs " +
                              scratch.string() + "' >/dev/null 2>&1";
  return std::system(command.c_str()) == 0;
}

/// `foresight run` of the smoke scenario (with video) into MOUNT/run, MOUNT a tmpfs mounted with
/// `options` in a private namespace: the exit code and the output, which ends with the line
/// "files: ..." naming what was left in MOUNT/run (listed before the namespace and its mount go).
testing::ProgramResult RunOnTmpfs(const fs::path& scratch, const std::string& options) {
  const fs::path mount = scratch / "mnt";
  fs::create_directories(mount);
  std::string script = "mount -t tmpfs -o " + options + " tmpfs " + Quote(mount) + " || exit 99\n";
  script += Quote(testing::BinaryDir() / "foresight") + " run " + testing::SmokeScenario() +
            " --out " + Quote(mount / "run") + testing::DataFlag() +
            " --quiet --no-predictor --controller reactive --no-plots\nrc=$?\n";
  script += "echo files: $(ls -A " + Quote(mount / "run") + " 2>/dev/null)\nexit $rc\n";
  std::ofstream(scratch / "script.sh") << script;
  return testing::RunShell("unshare -rm sh " + Quote(scratch / "script.sh"), scratch / "out.log");
}

/// The names after "files:" in RunOnTmpfs's output.
std::string FilesLeft(const std::string& output) {
  const auto at = output.rfind("files:");
  return at == std::string::npos ? "(no listing)" : output.substr(at + 6);
}

// The smoke run needs about 70 KB (video 32 KB, log.csv 28 KB, summary 3 KB, report 12 KB).
// With 40 KB the video is written and log.csv is not; with 24 KB the video's own trailer fails.
TEST(DiskFullTest, RunLeavesNoneOfItsOutputs) {
  const fs::path scratch = testing::ScratchDir();
  if (!CanMountTmpfs(scratch)) GTEST_SKIP() << "cannot mount a tmpfs in a private namespace here";
  for (const char* size : {"40k", "24k"}) {
    SCOPED_TRACE(size);
    const auto r = RunOnTmpfs(scratch, std::string("size=") + size);
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_THAT(r.output, HasSubstr("run/log.csv: write failed: No space left on device"));
    // ffmpeg itself exits 0 after a failed trailer unless told otherwise (-xerror).
    if (std::string(size) == "24k") {
      EXPECT_THAT(r.output, HasSubstr("error: ffmpeg failed"));
    }
    // No truncated video, no scenario.yaml or log without the summary that says what they are.
    EXPECT_EQ(FilesLeft(r.output), "\n") << r.output;
  }
}

TEST(DiskFullTest, ReadOnlyFolderIsAnInputError) {
  const fs::path scratch = testing::ScratchDir();
  if (!CanMountTmpfs(scratch)) GTEST_SKIP() << "cannot mount a tmpfs in a private namespace here";
  const auto r = RunOnTmpfs(scratch, "ro,size=64k");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_THAT(r.output, HasSubstr("mnt/run"));
  EXPECT_THAT(r.output, HasSubstr("Read-only file system"));
  EXPECT_EQ(FilesLeft(r.output), "\n") << r.output;
}

// The clip is read when the run starts, not when it was validated: a change in between is the
// run's input error, never a run on stale or half-read data.
TEST(DataChangeTest, ClipChangedOrRemovedAfterValidate) {
  const fs::path scratch = testing::ScratchDir();
  const fs::path root = scratch / "h36m";
  const fs::path clip_dir = root / "dataset" / "S9";
  fs::create_directories(clip_dir);
  fs::copy_file(testing::DataRoot() / "dataset/S9/directions_1.txt.gz",
                clip_dir / "directions_1.txt.gz");
  const std::string data = " --data " + Quote(root);
  const auto valid = RunForesight("validate " + testing::SmokeScenario() + data, scratch / "v.log");
  ASSERT_EQ(valid.exit_code, 0) << valid.output;

  // Line 100 loses its last value.
  const auto unzip = testing::RunShell("gzip -dc " + Quote(clip_dir / "directions_1.txt.gz") +
                                           " > " + Quote(clip_dir / "directions_1.txt") +
                                           " && rm " + Quote(clip_dir / "directions_1.txt.gz"),
                                       scratch / "gzip.log");
  ASSERT_EQ(unzip.exit_code, 0) << unzip.output;
  std::string text = ReadBytes(clip_dir / "directions_1.txt");
  std::size_t at = 0;
  for (int line = 1; line < 100; ++line) at = text.find('\n', at) + 1;
  const std::size_t end = text.find('\n', at);
  text.erase(text.rfind(',', end), end - text.rfind(',', end));
  std::ofstream(clip_dir / "directions_1.txt", std::ios::binary) << text;

  const std::string run = "run " + testing::SmokeScenario() + data +
                          " --quiet --no-video --no-predictor --controller reactive --out ";
  const auto changed = RunForesight(run + Quote(scratch / "changed"), scratch / "changed.log");
  EXPECT_EQ(changed.exit_code, 2) << changed.output;
  EXPECT_THAT(changed.output, HasSubstr("S9/directions_1.txt:100: expected 99 values, found 98"));
  EXPECT_FALSE(fs::exists(scratch / "changed" / "summary.json"));

  fs::remove(clip_dir / "directions_1.txt");
  const auto removed = RunForesight(run + Quote(scratch / "removed"), scratch / "removed.log");
  EXPECT_EQ(removed.exit_code, 2) << removed.output;
  EXPECT_THAT(removed.output, HasSubstr("directions_1"));
  EXPECT_FALSE(fs::exists(scratch / "removed" / "summary.json"));
}

}  // namespace
}  // namespace foresight
