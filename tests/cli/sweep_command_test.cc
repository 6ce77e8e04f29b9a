// End-to-end tests of `foresight sweep` (the real executable and real runs): a 2 scenario x 2
// controller sweep, its resumption (complete runs are kept, a broken one is redone), and the
// emitted job list run by hand and collected.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "cli_test_util.h"

namespace foresight {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::ReadBytes;
using testing::RunForesight;

int CountLines(const fs::path& path) {
  std::ifstream in(path);
  int n = 0;
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

// smoke.yaml and a copy with the person further away, in dir.
std::string TwoScenarios(const fs::path& dir) {
  fs::create_directories(dir);
  const fs::path smoke = testing::SourceDir() / "scenarios" / "smoke.yaml";
  fs::copy_file(smoke, dir / "near.yaml");
  std::string text = ReadBytes(smoke);
  const std::string from = "position: [1.0, 0.0, 0.0]";
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos);
  text.replace(at, from.size(), "position: [1.4, 0.0, 0.0]");
  text += "vary:\n  position_x: [1.3, 1.6]\n";  // each seed places the person anew
  std::ofstream(dir / "far.yaml") << text;
  return testing::Quote(dir);
}

std::string Common() {
  return " --controllers none,reactive --no-predictor --jobs 2" + testing::DataFlag();
}

TEST(SweepCommandTest, RunsResumesAndRedoesABrokenRun) {
  const fs::path scratch = testing::ScratchDir();
  const std::string scenarios = TwoScenarios(scratch / "scenarios");
  const fs::path out = scratch / "sweep";
  const std::string args =
      "sweep " + scenarios + Common() + " --seeds 2 --out '" + out.string() + "'";
  const auto first = RunForesight(args, scratch / "first.log");
  ASSERT_EQ(first.exit_code, 0) << first.output;
  EXPECT_THAT(first.output, HasSubstr("8 runs, 0 already complete, 8 to run"));
  EXPECT_THAT(first.output, HasSubstr("8/8 runs done, 0 failed"));
  EXPECT_EQ(CountLines(out / "sweep.csv"), 9);
  const std::string md = ReadBytes(out / "sweep.md");
  EXPECT_THAT(md, HasSubstr("Runs: 8 complete of 8 (2 scenarios x 2 controllers x 2 seeds)"));
  EXPECT_THAT(md, HasSubstr("| none | 4/4 |"));
  EXPECT_THAT(md, HasSubstr("| reactive | 4/4 |"));
  // The seed reaches the run: the varied scenario's two seeds stand the person elsewhere (the
  // resolved scenario.yaml holds the draw), the fixed one's do not.
  auto scenario_of = [&](const std::string& run) {
    return ReadBytes(out / "runs" / run / "scenario.yaml");
  };
  const std::string far1 = scenario_of("far/none/seed1"), far2 = scenario_of("far/none/seed2");
  EXPECT_EQ(far1.find("\nvary:"), std::string::npos);
  EXPECT_NE(far1.substr(far1.find("position:"), 40), far2.substr(far2.find("position:"), 40));
  const std::string near1 = scenario_of("near/none/seed1"), near2 = scenario_of("near/none/seed2");
  EXPECT_EQ(near1.substr(near1.find("position:"), 40), near2.substr(near2.find("position:"), 40));
  // The CSV's numbers are the runs' own.
  const std::string summary = ReadBytes(out / "runs/far/reactive/seed1/summary.json");
  EXPECT_THAT(summary, HasSubstr("\"controller_mode\": \"reactive\""));

  const fs::path kept = out / "runs/near/none/seed1/summary.json";
  const auto kept_time = fs::last_write_time(kept);
  std::ofstream(out / "runs/far/none/seed1/summary.json") << "{\"complete\": tr";
  const auto second = RunForesight(args, scratch / "second.log");
  ASSERT_EQ(second.exit_code, 0) << second.output;
  EXPECT_THAT(second.output, HasSubstr("8 runs, 7 already complete, 1 to run"));
  EXPECT_EQ(fs::last_write_time(kept), kept_time);  // not run again
  EXPECT_THAT(ReadBytes(out / "runs/far/none/seed1/summary.json"), HasSubstr("\"complete\": true"));

  const auto bad = RunForesight(
      "sweep " + scenarios + " --controllers reactive,slow --out '" + out.string() + "'",
      scratch / "bad.log");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_THAT(bad.output, HasSubstr("unknown controller 'slow'"));
}

TEST(SweepCommandTest, EmittedJobsRunByHandAndCollect) {
  const fs::path scratch = testing::ScratchDir();
  const std::string scenarios = TwoScenarios(scratch / "scenarios");
  const fs::path out = scratch / "emitted";
  const auto emit = RunForesight("sweep " + scenarios + Common() + " --emit '" + out.string() + "'",
                                 scratch / "emit.log");
  ASSERT_EQ(emit.exit_code, 0) << emit.output;
  EXPECT_THAT(emit.output, HasSubstr("wrote 4 jobs"));
  EXPECT_EQ(CountLines(out / "jobs.txt"), 4);
  EXPECT_FALSE(fs::exists(out / "runs"));  // nothing ran
  // Run the first job as GNU parallel or a Slurm task would: its line, by the shell.
  std::ifstream jobs(out / "jobs.txt");
  std::string line;
  std::getline(jobs, line);
  ASSERT_EQ(std::system(("bash -c '" + line + "'").c_str()), 0) << line;
  const auto collect =
      RunForesight("sweep --collect '" + out.string() + "' --no-plots", scratch / "collect.log");
  EXPECT_EQ(collect.exit_code, 1) << collect.output;  // three runs are missing
  EXPECT_THAT(collect.output, HasSubstr("1 of 4 runs complete"));
  const std::string md = ReadBytes(out / "sweep.md");
  EXPECT_THAT(md, HasSubstr("Runs: 1 complete of 4"));
  EXPECT_THAT(md, HasSubstr("| far | reactive | 1 | missing | no summary.json"));
  EXPECT_EQ(CountLines(out / "sweep.csv"), 5);
}

}  // namespace
}  // namespace foresight
