// A sweep (issue 11): every scenario x controller x seed as one `foresight run` into its own
// folder, and the tables built from whatever runs are complete. The job list, the state of a
// run folder and the tables live here, apart from how the runs are executed (the CLI's local
// process pool, GNU parallel or a Slurm array all run the same job list), so that the local
// sweep and `foresight sweep --collect` share one code path.
//
//   DIR/jobs.json        the job list (what --collect reads)
//   DIR/jobs.txt         one `foresight run ...` command per line (GNU parallel, Slurm)
//   DIR/sweep.sbatch     a Slurm array script over jobs.txt
//   DIR/runs/<scenario>/<controller>/seed<N>/   each run's own folder (run.h) and run.log
//   DIR/sweep.csv, DIR/sweep.md                  the tables (CollectSweep)
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace foresight::sim {

struct SweepJob {
  std::string scenario;                 ///< the scenario file's stem (unique within a sweep)
  std::filesystem::path scenario_path;  ///< absolute
  std::string controller;               ///< one of the five modes
  int seed = 1;                         ///< overrides the scenario's seed
  std::filesystem::path out_dir;        ///< DIR/runs/<scenario>/<controller>/seed<N>, absolute
};

/// A run's folder inside the sweep folder: runs/<scenario>/<controller>/seed<N> (relative).
std::filesystem::path SweepRunFolder(const std::string& scenario, const std::string& controller,
                                     int seed);

/// Scenario files from arguments that are files or folders (a folder gives its *.yaml, sorted).
/// @throws InputError naming the argument if it does not exist, a folder holds no scenario, or
///   two files share a stem
std::vector<std::filesystem::path> ExpandScenarioArguments(std::span<const std::string> args);

/// "none, reactive" -> {"none", "reactive"}: the --controllers flag of sweep and compare; every
/// name (spaces trimmed) one of the five modes, none empty, no repeats.
/// @throws InputError quoting the flag and naming the bad entry
std::vector<std::string> ParseControllerList(const std::string& list);

/// Scenario-major, then controller, then seed 1..num_seeds.
std::vector<SweepJob> MakeSweepJobs(std::span<const std::filesystem::path> scenarios,
                                    std::span<const std::string> controllers, int num_seeds,
                                    const std::filesystem::path& out_dir);

/// The `foresight run` arguments of a job (after the program): the run writes no video and no
/// plots, and `extra` (e.g. --data D, --model M) is appended.
std::vector<std::string> RunArguments(const SweepJob& job, std::span<const std::string> extra);

/// jobs.json, jobs.txt (program + RunArguments, shell-quoted, one per line) and sweep.sbatch,
/// written atomically.
void WriteSweepJobFiles(std::span<const SweepJob> jobs, const std::filesystem::path& dir,
                        const std::string& program, std::span<const std::string> extra);
/// The jobs of DIR/jobs.json, their run folders under DIR as it is now (DIR/runs/<scenario>/
/// <controller>/seed<N>): a sweep folder moved or copied elsewhere still collects.
/// @throws InputError naming DIR/jobs.json if it is missing or malformed
std::vector<SweepJob> ReadSweepJobFile(const std::filesystem::path& dir);

enum class RunFolderState {
  kComplete,    ///< summary.json says "complete": true
  kIncomplete,  ///< summary.json says "complete": false (interrupted or failed mid-way)
  kBroken,      ///< summary.json is unreadable or malformed
  kMissing,     ///< no summary.json
};
/// "complete", "incomplete", "broken", "missing" (sweep.csv's state column).
std::string RunFolderStateToString(RunFolderState state);
/// The state of a run folder; *why says what is wrong for the last two.
RunFolderState ReadRunFolderState(const std::filesystem::path& dir, std::string* why = nullptr);

/// One run's row: the job, its state, and the metrics of safety.md 7 (NaN where the summary
/// has none, e.g. slowdown without a nominal cycle).
struct SweepRow {
  SweepJob job;
  RunFolderState state = RunFolderState::kMissing;
  std::string problem;         ///< why the run is not complete
  std::vector<double> values;  ///< SweepColumns() order
};
/// The metric columns of sweep.csv, in order.
std::span<const std::string> SweepColumns();
/// Reads the job's summary.json (only the numbers are kept: memory stays flat in the runs).
SweepRow CollectSweepRow(const SweepJob& job);

/// The mean and its 95 % percentile-bootstrap interval (resamples with a fixed seed: the same
/// values give the same interval). NaN values are left out; all NaN -> all NaN.
struct MeanInterval {
  double mean = 0.0, lo = 0.0, hi = 0.0;
  int count = 0;
};
MeanInterval BootstrapMean(std::span<const double> values, int resamples = 2000,
                           std::uint64_t seed = 0);

/// sweep.csv: a header line, then one line per row (state and problem included).
std::string FormatSweepCsv(std::span<const SweepRow> rows);
/// sweep.md: per controller totals and means with intervals over its complete runs; where gp
/// did worse than another mode on the same scenario and seed; the runs that are not complete.
std::string FormatSweepMarkdown(std::span<const SweepRow> rows, const std::string& command);

/// Every job's row and sweep.md's text, as CollectSweep wrote them.
struct SweepTables {
  std::vector<SweepRow> rows;
  std::string markdown;
};
/// Collects every job's row and writes DIR/sweep.csv and DIR/sweep.md atomically.
SweepTables CollectSweep(std::span<const SweepJob> jobs, const std::filesystem::path& dir,
                         const std::string& command);

}  // namespace foresight::sim
