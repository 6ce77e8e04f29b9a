// Tests src/sim/run_folder.cc (a run owns its folder, issue 12) directly and through
// `foresight run`: a rerun without video removes the first run's video, a user's files survive,
// a held folder is refused (exit 2, naming the folder and the PID), a stale lock is taken over.
#include "foresight/sim/run_folder.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_test_util.h"
#include "foresight/predictor/error.h"

namespace foresight::sim {
namespace {

namespace fs = std::filesystem;
using testing::ReadBytes;
using testing::RunForesight;

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

/// A PID no process has: above the kernel's pid_max.
long DeadPid() {
  long pid_max = 4194304;
  std::ifstream("/proc/sys/kernel/pid_max") >> pid_max;
  return pid_max + 1;
}

/// The smoke scenario cut to 0.4 s with a 64 x 48 video (run with the reactive controller and no
/// predictor, so that it needs no model path relative to the scenario).
fs::path TinyScenario(const fs::path& dir) {
  std::string yaml = ReadBytes(testing::SourceDir() / "scenarios/smoke.yaml");
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"duration: 3.0", "duration: 0.4"},
        {"width: 320", "width: 64"},
        {"height: 240", "height: 48"}}) {
    const auto at = yaml.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) yaml.replace(at, from.size(), to);
  }
  const fs::path path = dir / "tiny.yaml";
  WriteText(path, yaml);
  return path;
}

std::string RunArgs(const fs::path& scenario, const fs::path& out, const std::string& extra) {
  return "run '" + scenario.string() + "' --out '" + out.string() + "' --data '" +
         testing::DataRoot().string() + "' --quiet --controller reactive --no-predictor " + extra;
}

TEST(RunFolderTest, KnownOutputNames) {
  for (const char* name :
       {"video.mp4", "log.csv", "summary.json", "scenario.yaml", "timeline.png", "report.html",
        "log.csv.tmp.123", "summary.json.tmp.7", "video.mp4.tmp.42.mp4", "timeline.png.tmp.9"}) {
    EXPECT_TRUE(IsRunOutputName(name)) << name;
  }
  for (const char* name :
       {"notes.txt", "log.csv.bak", "log.csv.tmp.", "log.csv.tmp.12a", "video.mp4.tmp.1.mkv",
        "video.mp4.tmp..mp4", "my_video.mp4", ".foresight.lock", "metrics.json"}) {
    EXPECT_FALSE(IsRunOutputName(name)) << name;
  }
}

TEST(RunFolderTest, RemovesOnlyKnownOutputs) {
  const fs::path dir = testing::ScratchDir();
  for (const char* name :
       {"video.mp4", "log.csv", "summary.json.tmp.99", "notes.txt", "log.csv.bak"})
    WriteText(dir / name, "x");
  fs::create_directories(dir / "scenario.yaml");  // a folder of that name is not an output
  EXPECT_EQ(RemovePreviousRunOutputs(dir),
            (std::vector<std::string>{"log.csv", "summary.json.tmp.99", "video.mp4"}));
  EXPECT_TRUE(fs::exists(dir / "notes.txt"));
  EXPECT_TRUE(fs::exists(dir / "log.csv.bak"));
  EXPECT_TRUE(fs::is_directory(dir / "scenario.yaml"));
  EXPECT_FALSE(fs::exists(dir / "video.mp4"));
}

TEST(RunFolderTest, LockIsExclusiveAndRemovedOnRelease) {
  const fs::path dir = testing::ScratchDir() / "out";
  {
    RunFolderLock lock(dir);
    EXPECT_TRUE(fs::is_directory(dir));
    EXPECT_EQ(ReadBytes(dir / kRunLockName), std::to_string(::getpid()) + "\n");
    // flock conflicts between two open files even in one process.
    try {
      RunFolderLock second(dir);
      ADD_FAILURE() << "a held folder was locked twice";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(dir.string() + ": folder in use by another foresight run (PID " +
                          std::to_string(::getpid())),
                std::string::npos)
          << what;
    }
    WriteText(dir / "log.csv", "kept");  // the folder is not empty: it stays
  }
  EXPECT_FALSE(fs::exists(dir / kRunLockName));
  EXPECT_TRUE(fs::exists(dir / "log.csv"));
  RunFolderLock again(dir);  // free again
  EXPECT_FALSE(again.taken_over_pid().has_value());
}

TEST(RunFolderTest, LockOfALiveProcessRefuses) {
  const fs::path dir = testing::ScratchDir();
  const long parent = ::getppid();  // alive, and not this process
  WriteText(dir / kRunLockName, std::to_string(parent) + "\n");
  EXPECT_THROW(RunFolderLock lock(dir), InputError);
  EXPECT_EQ(ReadBytes(dir / kRunLockName), std::to_string(parent) + "\n");  // left alone
}

TEST(RunFolderTest, StaleLockIsTakenOver) {
  const fs::path dir = testing::ScratchDir();
  WriteText(dir / kRunLockName, std::to_string(DeadPid()) + "\n");
  RunFolderLock lock(dir);
  EXPECT_EQ(lock.taken_over_pid(), DeadPid());
  EXPECT_EQ(ReadBytes(dir / kRunLockName), std::to_string(::getpid()) + "\n");
}

TEST(RunFolderTest, ReleaseRemovesAFolderItCreatedWhileEmpty) {
  const fs::path dir = testing::ScratchDir() / "new";
  { RunFolderLock lock(dir); }
  EXPECT_FALSE(fs::exists(dir));
  fs::create_directories(dir);
  { RunFolderLock lock(dir); }
  EXPECT_TRUE(fs::exists(dir));  // it existed before: never removed
}

TEST(RunFolderTest, NotAFolderIsAnInputError) {
  const fs::path file = testing::ScratchDir() / "file";
  WriteText(file, "x");
  EXPECT_THROW(RunFolderLock lock(file), InputError);
}

TEST(RunFolderCommandTest, RerunWithoutVideoRemovesTheStaleVideoAndKeepsUserFiles) {
  const fs::path scratch = testing::ScratchDir();
  const fs::path scenario = TinyScenario(scratch);
  const fs::path out = scratch / "out";
  auto first = RunForesight(RunArgs(scenario, out, ""), scratch / "first.log");
  ASSERT_EQ(first.exit_code, 0) << first.output;
  ASSERT_TRUE(fs::exists(out / "video.mp4")) << first.output;
  WriteText(out / "notes.txt", "mine");
  WriteText(out / "log.csv.tmp.12345", "left by a killed run");
  fs::create_directories(out / "plots");
  WriteText(out / "plots" / "video.mp4", "a user's file in a sub-folder");

  auto second = RunForesight(RunArgs(scenario, out, "--no-video"), scratch / "second.log");
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_FALSE(fs::exists(out / "video.mp4"));
  EXPECT_FALSE(fs::exists(out / "log.csv.tmp.12345"));
  EXPECT_NE(second.output.find("removed the previous run's log.csv.tmp.12345, video.mp4"),
            std::string::npos)
      << second.output;
  EXPECT_EQ(ReadBytes(out / "notes.txt"), "mine");
  EXPECT_EQ(ReadBytes(out / "plots" / "video.mp4"), "a user's file in a sub-folder");
  EXPECT_FALSE(fs::exists(out / kRunLockName));
  const nlohmann::json summary = testing::LoadJson(out / "summary.json");
  EXPECT_EQ(summary["complete"], true);
  EXPECT_EQ(summary["video"]["written"], false);
}

TEST(RunFolderCommandTest, FolderHeldByALivePidIsRefused) {
  const fs::path scratch = testing::ScratchDir();
  const fs::path scenario = TinyScenario(scratch);
  const fs::path out = scratch / "out";
  fs::create_directories(out);
  const std::string pid = std::to_string(::getpid());  // this test: alive
  WriteText(out / kRunLockName, pid + "\n");
  WriteText(out / "summary.json", "the holder's");
  auto r = RunForesight(RunArgs(scenario, out, "--no-video"), scratch / "run.log");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(
      r.output.find("error: " + out.string() + ": folder in use by another foresight run (PID " +
                    pid + ", lock file .foresight.lock)"),
      std::string::npos)
      << r.output;
  EXPECT_EQ(ReadBytes(out / kRunLockName), pid + "\n");
  EXPECT_EQ(ReadBytes(out / "summary.json"), "the holder's");
  EXPECT_FALSE(fs::exists(out / "log.csv"));
}

TEST(RunFolderCommandTest, FolderLockedByARunningHolderIsRefused) {
  // The real mechanism: the lock held (flock) by another process, here this test.
  const fs::path scratch = testing::ScratchDir();
  const fs::path scenario = TinyScenario(scratch);
  const fs::path out = scratch / "out";
  RunFolderLock held(out);
  auto r = RunForesight(RunArgs(scenario, out, "--no-video"), scratch / "run.log");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("(PID " + std::to_string(::getpid()) + ","), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(out / "summary.json"));
}

TEST(RunFolderCommandTest, StaleLockIsTakenOverWithAWarning) {
  const fs::path scratch = testing::ScratchDir();
  const fs::path scenario = TinyScenario(scratch);
  const fs::path out = scratch / "out";
  fs::create_directories(out);
  const std::string pid = std::to_string(DeadPid());
  WriteText(out / kRunLockName, pid + "\n");
  auto r = RunForesight(RunArgs(scenario, out, "--no-video"), scratch / "run.log");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(
      r.output.find("warning: " + out.string() + ": taking over the stale lock of PID " + pid),
      std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(out / kRunLockName));
  EXPECT_EQ(testing::LoadJson(out / "summary.json")["complete"], true);
}

TEST(RunFolderCommandTest, InputErrorLeavesTheFolderAsItWas) {
  const fs::path scratch = testing::ScratchDir();
  const fs::path out = scratch / "out";
  fs::create_directories(out);
  WriteText(out / "video.mp4", "an earlier run's");
  auto r = RunForesight("run '" + (testing::SourceDir() / "scenarios/smoke.yaml").string() +
                            "' --out '" + out.string() + "' --model /nonexistent/model.fsgp",
                        scratch / "run.log");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_EQ(ReadBytes(out / "video.mp4"), "an earlier run's");
  EXPECT_FALSE(fs::exists(out / kRunLockName));
}

}  // namespace
}  // namespace foresight::sim
