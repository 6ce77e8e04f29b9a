// Tests the sweep's pieces (sweep.h): the bootstrap interval against known cases, the job list
// and its files, run-folder states, the row read from a summary, and the tables' verdicts on
// scripted rows.
#include "foresight/sim/sweep.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <random>

#include "common/test_util.h"
#include "foresight/predictor/error.h"

namespace foresight::sim {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::ThrowsMessage;

void Write(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

double Column(const SweepRow& row, const std::string& name) {
  const auto columns = SweepColumns();
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return row.values[i];
  }
  ADD_FAILURE() << "no column " << name;
  return 0.0;
}

TEST(SweepTest, BootstrapIntervalOfKnownSamples) {
  // Constant values: the interval is the value itself.
  const std::vector<double> same(7, 2.5);
  const MeanInterval c = BootstrapMean(same);
  EXPECT_EQ(c.mean, 2.5);
  EXPECT_EQ(c.lo, 2.5);
  EXPECT_EQ(c.hi, 2.5);
  EXPECT_EQ(c.count, 7);
  // Normal samples: the interval is about mean -+ 1.96 sd / sqrt(n), and repeatable.
  std::mt19937_64 rng(3);
  std::normal_distribution<double> normal(1.0, 2.0);
  std::vector<double> v(400);
  for (double& x : v) x = normal(rng);
  const double mean = std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  double ss = 0.0;
  for (double x : v) ss += (x - mean) * (x - mean);
  const double se = std::sqrt(ss / (v.size() - 1)) / std::sqrt(static_cast<double>(v.size()));
  const MeanInterval m = BootstrapMean(v);
  EXPECT_NEAR(m.mean, mean, 1e-12);
  EXPECT_NEAR(m.hi - m.lo, 2 * 1.96 * se, 0.15 * 2 * 1.96 * se);
  EXPECT_LT(m.lo, m.mean);
  EXPECT_GT(m.hi, m.mean);
  const MeanInterval again = BootstrapMean(v);
  EXPECT_EQ(again.lo, m.lo);
  EXPECT_EQ(again.hi, m.hi);
  // NaN is left out; nothing left gives NaN.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> with_nan = {1.0, nan, 3.0};
  EXPECT_EQ(BootstrapMean(with_nan).count, 2);
  EXPECT_EQ(BootstrapMean(with_nan).mean, 2.0);
  const std::vector<double> only_nan = {nan};
  EXPECT_TRUE(std::isnan(BootstrapMean(only_nan).mean));
}

TEST(SweepTest, JobsScenariosAndControllers) {
  const fs::path scratch = testing::ScratchDir();
  const fs::path dir = scratch / "scenarios";
  Write(dir / "b.yaml", "name: b\n");
  Write(dir / "a.yaml", "name: a\n");
  Write(dir / "notes.txt", "not a scenario\n");
  Write(dir / "other" / "a.yaml", "name: a2\n");
  const std::vector<std::string> args = {dir.string()};
  const auto found = ExpandScenarioArguments(args);
  ASSERT_EQ(found.size(), 2u);
  EXPECT_EQ(found[0].filename(), "a.yaml");
  EXPECT_EQ(found[1].filename(), "b.yaml");
  const std::vector<std::string> clash = {dir.string(), (dir / "other" / "a.yaml").string()};
  EXPECT_THAT([&] { ExpandScenarioArguments(clash); },
              ThrowsMessage<InputError>(HasSubstr("has the same name as")));
  const std::vector<std::string> missing = {(dir / "nope.yaml").string()};
  EXPECT_THAT([&] { ExpandScenarioArguments(missing); },
              ThrowsMessage<InputError>(HasSubstr("no such scenario file or folder")));

  EXPECT_EQ(ParseControllerList("reactive,gp"), (std::vector<std::string>{"reactive", "gp"}));
  EXPECT_THAT([] { ParseControllerList("reactive,fast"); },
              ThrowsMessage<InputError>(HasSubstr("unknown controller 'fast'")));
  EXPECT_THAT([] { ParseControllerList("gp,gp"); },
              ThrowsMessage<InputError>(HasSubstr("controller 'gp' is listed twice")));

  const std::vector<std::string> controllers = {"reactive", "gp"};
  const fs::path out = scratch / "sweep";
  const auto jobs = MakeSweepJobs(found, controllers, 3, out);
  ASSERT_EQ(jobs.size(), 12u);
  EXPECT_EQ(jobs[0].scenario, "a");
  EXPECT_EQ(jobs[0].controller, "reactive");
  EXPECT_EQ(jobs[2].seed, 3);
  EXPECT_EQ(jobs[3].controller, "gp");
  EXPECT_EQ(jobs[11].out_dir, fs::absolute(out) / "runs" / "b" / "gp" / "seed3");

  const std::vector<std::string> extra = {"--data", "/d d"};
  WriteSweepJobFiles(jobs, out, "/bin/foresight", extra);
  const auto back = ReadSweepJobFile(out);
  ASSERT_EQ(back.size(), jobs.size());
  EXPECT_EQ(back[7].out_dir, jobs[7].out_dir);
  EXPECT_EQ(back[7].seed, jobs[7].seed);
  std::ifstream lines(out / "jobs.txt");
  std::string first;
  std::getline(lines, first);
  EXPECT_THAT(first, HasSubstr("/bin/foresight run "));
  EXPECT_THAT(first, HasSubstr("--controller reactive --seed 1"));
  EXPECT_THAT(first, HasSubstr("--data '/d d'"));  // quoted for the shell
  EXPECT_THAT(first, HasSubstr("run.log"));
  int count = 1;
  for (std::string l; std::getline(lines, l);) ++count;
  EXPECT_EQ(count, 12);
  std::ifstream script(out / "sweep.sbatch");
  const std::string sbatch((std::istreambuf_iterator<char>(script)), {});
  EXPECT_THAT(sbatch, HasSubstr("#SBATCH --array=1-12"));
  EXPECT_THAT(sbatch, HasSubstr("SLURM_ARRAY_TASK_ID"));
  EXPECT_THAT([&] { ReadSweepJobFile(out / "runs"); },
              ThrowsMessage<InputError>(HasSubstr("jobs.json")));
  // Moved elsewhere (copied back from a cluster's scratch, say), its runs are where it is now.
  const fs::path moved = scratch / "moved";
  fs::rename(out, moved);
  const auto again = ReadSweepJobFile(moved);
  ASSERT_EQ(again.size(), jobs.size());
  EXPECT_EQ(again[11].out_dir, fs::absolute(moved) / "runs" / "b" / "gp" / "seed3");
  EXPECT_EQ(again[11].scenario_path, jobs[11].scenario_path);
}

TEST(SweepTest, RunFolderStatesAndRows) {
  const fs::path dir = testing::ScratchDir() / "states";
  SweepJob job;
  job.scenario = "s";
  job.controller = "gp";
  job.out_dir = dir / "missing";
  EXPECT_EQ(ReadRunFolderState(job.out_dir), RunFolderState::kMissing);
  EXPECT_EQ(CollectSweepRow(job).state, RunFolderState::kMissing);
  Write(dir / "broken" / "summary.json", "{\"complete\": tr");
  std::string why;
  EXPECT_EQ(ReadRunFolderState(dir / "broken", &why), RunFolderState::kBroken);
  EXPECT_THAT(why, HasSubstr("malformed"));
  Write(dir / "partial" / "summary.json", "{\"complete\": false, \"error\": \"interrupted\"}");
  EXPECT_EQ(ReadRunFolderState(dir / "partial", &why), RunFolderState::kIncomplete);
  EXPECT_EQ(why, "interrupted");
  Write(dir / "done" / "summary.json",
        R"({"complete": true, "task_cycles": 2, "slowdown": null, "success": true,
            "n_pstop_by_cause": {"PREDICTED_NO_ALTERNATIVE": 3},
            "prediction": {"horizons": {"1.0": {"coverage": 0.9}}}})");
  job.out_dir = dir / "done";
  const SweepRow row = CollectSweepRow(job);
  EXPECT_EQ(row.state, RunFolderState::kComplete);
  EXPECT_EQ(Column(row, "cycles"), 2.0);
  EXPECT_TRUE(std::isnan(Column(row, "slowdown")));
  EXPECT_EQ(Column(row, "success"), 1.0);
  EXPECT_EQ(Column(row, "n_pstop_predicted_no_alternative"), 3.0);
  EXPECT_EQ(Column(row, "coverage_1.0"), 0.9);
  EXPECT_TRUE(std::isnan(Column(row, "coverage_2.0")));
  const std::string csv = FormatSweepCsv(std::vector<SweepRow>{row});
  EXPECT_THAT(csv, HasSubstr("scenario,controller,seed,state,cycles,"));
  EXPECT_THAT(csv, HasSubstr("\ns,gp,1,complete,2,"));
}

// A complete row with the given cycles, contacts and unsafe time.
SweepRow Scripted(const std::string& controller, int seed, double cycles, double contacts,
                  double unsafe) {
  SweepRow r;
  r.job.scenario = "cell";
  r.job.controller = controller;
  r.job.seed = seed;
  r.state = RunFolderState::kComplete;
  r.values.assign(SweepColumns().size(), 0.0);
  const auto columns = SweepColumns();
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == "cycles") r.values[i] = cycles;
    if (columns[i] == "n_contact") r.values[i] = contacts;
    if (columns[i] == "t_unsafe") r.values[i] = unsafe;
  }
  return r;
}

TEST(SweepTest, MarkdownSaysWhereGpLostAndListsFailedRuns) {
  std::vector<SweepRow> rows = {Scripted("reactive", 1, 2, 0, 0.0), Scripted("gp", 1, 1, 0, 0.0),
                                Scripted("reactive", 2, 1, 0, 0.0), Scripted("gp", 2, 3, 1, 0.5)};
  SweepRow failed = Scripted("gp", 3, 0, 0, 0);
  failed.state = RunFolderState::kIncomplete;
  failed.problem = "interrupted";
  rows.push_back(failed);
  const std::string md = FormatSweepMarkdown(rows, "foresight sweep x");
  EXPECT_THAT(md, HasSubstr("Runs: 4 complete of 5 (1 scenarios x 2 controllers x 3 seeds)"));
  // gp's totals come from its two complete runs: 4 cycles, 1 contact.
  EXPECT_THAT(md, HasSubstr("| gp | 2/3 | 4 | 1 |"));
  EXPECT_THAT(md, HasSubstr("| cell | 1 | reactive | fewer cycles (1 vs 2) |"));
  EXPECT_THAT(md, HasSubstr("| cell | 2 | reactive | more contacts (1 vs 0); longer t_unsafe"));
  EXPECT_THAT(md, HasSubstr("| cell | gp | 3 | incomplete | interrupted"));
  const std::vector<SweepRow> fair = {Scripted("reactive", 1, 1, 0, 0.0),
                                      Scripted("gp", 1, 2, 0, 0.0)};
  EXPECT_THAT(FormatSweepMarkdown(fair, ""), HasSubstr("Nowhere."));
}

// "Nowhere." only when gp was compared: a sweep without gp, or without a complete run of
// another mode beside a complete gp run, says so.
TEST(SweepTest, MarkdownSaysWhenThereIsNoGpToCompare) {
  const std::vector<SweepRow> no_gp = {Scripted("none", 1, 1, 0, 0.0),
                                       Scripted("reactive", 1, 1, 0, 0.0)};
  const std::string md = FormatSweepMarkdown(no_gp, "");
  EXPECT_THAT(md, HasSubstr("`gp` is not among the sweep's controllers (none, reactive): "
                            "nothing to compare."));
  EXPECT_THAT(md, Not(HasSubstr("Nowhere")));
  SweepRow failed = Scripted("reactive", 1, 0, 0, 0.0);
  failed.state = RunFolderState::kIncomplete;
  const std::vector<SweepRow> alone = {Scripted("gp", 1, 1, 0, 0.0), failed};
  const std::string alone_md = FormatSweepMarkdown(alone, "");
  EXPECT_THAT(alone_md, HasSubstr("Nothing to compare: no scenario and seed has both a complete "
                                  "gp run and a complete run of another mode."));
  EXPECT_THAT(alone_md, Not(HasSubstr("Nowhere")));
  EXPECT_THAT(FormatSweepMarkdown(std::vector<SweepRow>{}, ""),
              HasSubstr("Nowhere (no complete runs)."));
}

}  // namespace
}  // namespace foresight::sim
