// `foresight sweep`: every scenario x controller x seed as its own `foresight run` process, J at
// a time, resumable; then sweep.csv, sweep.md and sweep.png from the complete runs (sweep.h).
// `--emit DIR` only writes the job list (GNU parallel, Slurm); `--collect DIR` only builds the
// tables from whatever runs of DIR's job list are complete: the same code path as after a local
// sweep.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "command_line.h"
#include "commands.h"
#include "foresight/predictor/error.h"
#include "foresight/sim/plot_script.h"
#include "foresight/sim/sweep.h"
#include "stop_signals.h"
#include "sweep_report.h"

extern char** environ;

namespace foresight::cli {
namespace {

namespace fs = std::filesystem;
using sim::SweepJob;

struct SweepCommandOptions {
  std::vector<std::string> scenarios;
  std::string controllers = "none,reactive,constant_velocity,gp,oracle";
  int seeds = 1;
  int jobs = 0;
  std::string out;
  std::string emit;
  std::string collect;
  std::string data;
  std::string model;
  bool no_plots = false;
  bool no_predictor = false;
  bool quiet = false;
  std::string command_line;
};

std::atomic<int> g_interrupted{0};  // the stopping signal, 0 while none
void OnInterrupt(int signal) { g_interrupted = signal; }

fs::path OwnExecutable() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the foresight executable (/proc/self/exe)");
  return exe;
}

std::vector<std::string> ExtraRunArguments(const SweepCommandOptions& o) {
  std::vector<std::string> extra;
  if (!o.data.empty()) extra.insert(extra.end(), {"--data", fs::absolute(o.data).string()});
  if (!o.model.empty()) extra.insert(extra.end(), {"--model", fs::absolute(o.model).string()});
  if (o.no_predictor) extra.emplace_back("--no-predictor");
  return extra;
}

// Starts `exe args...` with stdout and stderr into log; the child's pid.
pid_t Spawn(const fs::path& exe, const std::vector<std::string>& args, const fs::path& log) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  std::vector<std::string> argv_s = {exe.string()};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + exe.string() + ": " + strerror(rc));
  return pid;
}

std::string Clock(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  char text[32];
  std::snprintf(text, sizeof(text), "%ld:%02ld", s / 60, s % 60);
  return text;
}

// Runs the jobs whose folder is not complete, `parallel` at a time. Returns false if interrupted.
bool RunJobs(const std::vector<SweepJob>& jobs, int parallel, const SweepCommandOptions& o) {
  const fs::path exe = OwnExecutable();
  const std::vector<std::string> extra = ExtraRunArguments(o);
  std::vector<const SweepJob*> todo;
  for (const SweepJob& job : jobs) {
    if (sim::ReadRunFolderState(job.out_dir) != sim::RunFolderState::kComplete)
      todo.push_back(&job);
  }
  const std::size_t skipped = jobs.size() - todo.size();
  if (!o.quiet) {
    std::printf("sweep: %zu runs, %zu already complete, %zu to run, %d at a time\n", jobs.size(),
                skipped, todo.size(), parallel);
    std::fflush(stdout);
  }
  const auto start = std::chrono::steady_clock::now();
  std::map<pid_t, const SweepJob*> running;
  std::size_t next = 0, done = 0, failed = 0;
  const bool tty = isatty(fileno(stderr)) != 0;
  auto progress = [&](const SweepJob* job, bool ok) {
    if (o.quiet) return;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double left =
        done > 0 ? elapsed / static_cast<double>(done) * static_cast<double>(todo.size() - done)
                 : 0.0;
    std::fprintf(stderr, "%ssweep: %zu/%zu runs done, %zu failed; %s elapsed, about %s left%s",
                 tty ? "\r" : "", done + skipped, jobs.size(), failed, Clock(elapsed).c_str(),
                 Clock(left).c_str(), tty ? "   " : "");
    if (!tty) {
      std::fprintf(stderr, " (%s %s seed %d %s)\n", job->scenario.c_str(), job->controller.c_str(),
                   job->seed, ok ? "complete" : "FAILED");
    } else if (!ok) {
      std::fprintf(stderr, "\nsweep: %s %s seed %d failed; see %s\n", job->scenario.c_str(),
                   job->controller.c_str(), job->seed, (job->out_dir / "run.log").c_str());
    }
  };
  while (next < todo.size() || !running.empty()) {
    while (!g_interrupted && next < todo.size() && static_cast<int>(running.size()) < parallel) {
      const SweepJob* job = todo[next++];
      fs::create_directories(job->out_dir);
      running[Spawn(exe, sim::RunArguments(*job, extra), job->out_dir / "run.log")] = job;
    }
    if (running.empty()) break;
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) {
        // Pass the interrupt on: each run then writes its outputs marked incomplete.
        for (const auto& [child, job] : running) kill(child, SIGINT);
        continue;
      }
      throw std::runtime_error(std::string("waitpid: ") + strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const SweepJob* job = it->second;
    running.erase(it);
    ++done;
    const bool ok = sim::ReadRunFolderState(job->out_dir) == sim::RunFolderState::kComplete;
    if (!ok) ++failed;
    progress(job, ok);
  }
  if (!o.quiet && tty) std::fprintf(stderr, "\n");
  return !g_interrupted;
}

// sweep.csv, sweep.md and the plot from the job list; the exit status follows the runs.
int CollectAndReport(const std::vector<SweepJob>& jobs, const fs::path& dir,
                     const SweepCommandOptions& o) {
  const sim::SweepTables tables = sim::CollectSweep(jobs, dir, o.command_line);
  const std::vector<sim::SweepRow>& rows = tables.rows;
  std::size_t complete = 0;
  for (const auto& r : rows) complete += r.state == sim::RunFolderState::kComplete ? 1 : 0;
  std::string plot = "";
  if (!o.no_plots) {
    const sim::PlotScriptResult p =
        sim::RunPlotScript("plot_sweep.py", dir, /*capture_output=*/true);
    plot = p.written() ? ", sweep.png" : "";
    if (!p.written() && !o.quiet)
      std::printf("sweep: sweep.png not written: %s\n", p.reason.c_str());
  }
  WriteSweepReport(dir, tables);
  std::printf("sweep: %zu of %zu runs complete; wrote %s: sweep.csv, sweep.md%s, sweep.html\n",
              complete, rows.size(), dir.c_str(), plot.c_str());
  if (complete < rows.size()) {
    std::printf(
        "sweep: %zu runs not complete (listed in sweep.md); rerun the same command to "
        "redo them\n",
        rows.size() - complete);
    return 1;
  }
  return 0;
}

void RunSweepCommand(const SweepCommandOptions& o) {
  const int given =
      (o.out.empty() ? 0 : 1) + (o.emit.empty() ? 0 : 1) + (o.collect.empty() ? 0 : 1);
  if (given != 1) throw InputError("give exactly one of --out DIR, --emit DIR, --collect DIR");
  if (!o.collect.empty()) {
    const fs::path dir = fs::absolute(o.collect);
    const int rc = CollectAndReport(sim::ReadSweepJobFile(dir), dir, o);
    if (rc != 0) std::exit(rc);
    return;
  }
  if (o.scenarios.empty()) throw InputError("no scenarios given (files or folders of *.yaml)");
  const auto scenarios = sim::ExpandScenarioArguments(o.scenarios);
  const auto controllers = sim::ParseControllerList(o.controllers);
  const fs::path dir = fs::absolute(o.emit.empty() ? o.out : o.emit);
  const std::vector<SweepJob> jobs = sim::MakeSweepJobs(scenarios, controllers, o.seeds, dir);
  sim::WriteSweepJobFiles(jobs, dir, OwnExecutable().string(), ExtraRunArguments(o));
  if (!o.emit.empty()) {
    std::printf(
        "sweep: wrote %zu jobs to %s: jobs.txt (one command per line), jobs.json, sweep.sbatch\n"
        "  GNU parallel: parallel -j %u < %s/jobs.txt\n"
        "  Slurm:        sbatch %s/sweep.sbatch\n"
        "  then:         foresight sweep --collect %s\n",
        jobs.size(), dir.c_str(), std::max(1u, std::thread::hardware_concurrency()), dir.c_str(),
        dir.c_str(), dir.c_str());
    return;
  }
  const int parallel =
      o.jobs > 0 ? o.jobs : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  bool finished = false;
  {
    const ScopedStopSignals stop_signals(OnInterrupt);
    finished = RunJobs(jobs, parallel, o);
  }
  const int rc = CollectAndReport(jobs, dir, o);
  if (!finished) {
    std::printf("sweep: interrupted; the tables hold the runs complete so far\n");
    std::exit(StopExitCode(g_interrupted));
  }
  if (rc != 0) std::exit(rc);
}

}  // namespace

void SetupSweepCommand(CLI::App& app) {
  auto o = std::make_shared<SweepCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "sweep",
      "Run every scenario x controller x seed (each its own 'foresight run', no video) and "
      "write sweep.csv, sweep.md (per-controller means with 95 % bootstrap intervals, where gp "
      "did worse) and sweep.png; resumable");
  cmd->add_option("scenarios", o->scenarios, "Scenario files or folders of *.yaml");
  cmd->add_option("--controllers", o->controllers, "Comma-separated controller modes")
      ->capture_default_str();
  cmd->add_option("--seeds", o->seeds, "Seeds 1..N per scenario and controller")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--jobs,-j", o->jobs, "Runs at a time (default: the number of cores)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", o->out,
                  "Sweep folder: jobs, runs/<scenario>/<controller>/seed<N>/, the tables. A run "
                  "whose summary.json is complete is not run again; others are redone");
  cmd->add_option("--emit", o->emit,
                  "Only write the job list to this folder: jobs.txt (one command per line, for "
                  "GNU parallel), jobs.json and a Slurm array script sweep.sbatch")
      ->option_text("DIR");
  cmd->add_option("--collect", o->collect,
                  "Only build sweep.csv / sweep.md / sweep.png from the complete runs of this "
                  "folder's job list")
      ->option_text("DIR");
  cmd->add_option("--data", o->data, "Dataset root passed to every run")
      ->check(CLI::ExistingDirectory);
  cmd->add_option("--model", o->model, "Predictor model file passed to every run")
      ->check(CLI::ExistingFile);
  cmd->add_flag("--no-predictor", o->no_predictor,
                "Every run without the GP predictor (controllers none and reactive only)");
  cmd->add_flag("--no-plots", o->no_plots, "Do not write sweep.png");
  cmd->add_flag("--quiet", o->quiet, "No progress output");
  cmd->callback([o, cmd]() {
    o->command_line = CommandLineOf(*cmd);
    RunSweepCommand(*o);
  });
}

}  // namespace foresight::cli
