// The sweep's job list, run-folder states and tables (sweep.h).
#include "foresight/sim/sweep.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/sim/controller.h"
#include "numeric.h"

namespace foresight::sim {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// A column of sweep.csv and where summary.json keeps it.
struct Column {
  std::string name;
  std::vector<std::string> path;
};

const std::vector<Column>& Columns() {
  static const std::vector<Column> columns = [] {
    std::vector<Column> c = {
        {"cycles", {"task_cycles"}},
        {"cycles_nominal", {"cycles_nominal"}},
        {"slowdown", {"slowdown"}},
        {"success", {"success"}},
        {"d_min", {"d_min"}},
        {"d_p05", {"d_p05"}},
        {"t_unsafe", {"t_unsafe"}},
        {"n_unsafe", {"n_unsafe"}},
        {"t_violation", {"t_violation"}},
        {"t_violation_moving", {"t_violation_moving"}},
        {"t_intrusion_stopped", {"t_intrusion_stopped"}},
        {"n_pstop", {"n_pstop"}},
    };
    for (const char* cause : {"CURRENT_VIOLATION", "PREDICTED_NO_ALTERNATIVE", "PREDICTION_STALE",
                              "CONTACT", "CONTROLLER_FAULT"}) {
      std::string name = std::string("n_pstop_") + cause;
      std::transform(name.begin(), name.end(), name.begin(), ::tolower);
      c.push_back({name, {"n_pstop_by_cause", cause}});
    }
    for (const char* key :
         {"pstop_time_total", "n_reroute_attempted", "n_reroute_accepted", "n_contact",
          "n_contact_critical", "n_contact_robot_stopped", "contact_energy_ratio_max",
          "n_collision_static", "n_collision_self", "alpha_mean"}) {
      c.push_back({key, {key}});
    }
    for (const char* h : {"0.4", "1.0", "2.0"}) {
      c.push_back({std::string("coverage_") + h, {"prediction", "horizons", h, "coverage"}});
      c.push_back(
          {std::string("radius_") + h, {"prediction", "horizons", h, "region_radius_mean"}});
    }
    c.push_back({"rtf", {"rtf"}});
    return c;
  }();
  return columns;
}

double NumberAt(const json& j, const std::vector<std::string>& path) {
  const json* node = &j;
  for (const std::string& key : path) {
    if (!node->is_object() || !node->contains(key)) return kNaN;
    node = &(*node)[key];
  }
  if (node->is_boolean()) return node->get<bool>() ? 1.0 : 0.0;
  return node->is_number() ? node->get<double>() : kNaN;
}

std::string ShellQuote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789_-./=:,+") == std::string::npos) {
    return s;
  }
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

}  // namespace

std::string RunFolderStateToString(RunFolderState s) {
  switch (s) {
    case RunFolderState::kComplete:
      return "complete";
    case RunFolderState::kIncomplete:
      return "incomplete";
    case RunFolderState::kBroken:
      return "broken";
    case RunFolderState::kMissing:
      return "missing";
  }
  return "?";
}

namespace {

std::string CsvField(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c == '\n' ? ' ' : c);
  return out + "\"";
}

std::string Fixed(double v, int digits = 3) {
  if (!std::isfinite(v)) return "-";
  char text[64];
  std::snprintf(text, sizeof(text), "%.*f", digits, v);
  return text;
}

int ColumnIndex(const std::string& name) {
  const auto& c = Columns();
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i].name == name) return static_cast<int>(i);
  }
  FORESIGHT_THROW_UNLESS(false, "no sweep column " + name);
  return -1;
}

}  // namespace

std::vector<fs::path> ExpandScenarioArguments(std::span<const std::string> args) {
  std::vector<fs::path> out;
  for (const std::string& arg : args) {
    const fs::path p = fs::absolute(arg).lexically_normal();
    std::error_code ec;
    if (fs::is_directory(p, ec)) {
      std::vector<fs::path> found;
      for (const auto& e : fs::directory_iterator(p)) {
        if (e.is_regular_file() && e.path().extension() == ".yaml") found.push_back(e.path());
      }
      if (found.empty()) throw InputError(p, 0, "folder holds no scenario (*.yaml)");
      std::sort(found.begin(), found.end());
      out.insert(out.end(), found.begin(), found.end());
    } else if (fs::is_regular_file(p, ec)) {
      out.push_back(p);
    } else {
      throw InputError(p, 0, "no such scenario file or folder");
    }
  }
  if (out.empty()) throw InputError("no scenarios given");
  std::map<std::string, fs::path> stems;
  for (const fs::path& p : out) {
    const auto [it, added] = stems.emplace(p.stem().string(), p);
    if (!added) {
      throw InputError(p, 0,
                       "has the same name as " + it->second.string() +
                           "; a sweep names each run folder after its scenario file");
    }
  }
  return out;
}

std::vector<std::string> ParseControllerList(const std::string& list) {
  const std::string flag = "--controllers '" + list + "'";
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = list.find(',', begin);
    std::string name = list.substr(begin, end == std::string::npos ? end : end - begin);
    name.erase(0, name.find_first_not_of(' '));
    name.erase(name.find_last_not_of(' ') + 1);
    if (name.empty()) throw InputError(flag + ": an empty controller name");
    ControllerMode mode;
    if (!StringToControllerMode(name, &mode)) {
      throw InputError(flag + ": unknown controller '" + name +
                       "' (one of none, reactive, constant_velocity, gp, oracle)");
    }
    if (std::find(out.begin(), out.end(), name) != out.end()) {
      throw InputError(flag + ": controller '" + name + "' is listed twice");
    }
    out.push_back(name);
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return out;
}

fs::path SweepRunFolder(const std::string& scenario, const std::string& controller, int seed) {
  return fs::path("runs") / scenario / controller / ("seed" + std::to_string(seed));
}

std::vector<SweepJob> MakeSweepJobs(std::span<const fs::path> scenarios,
                                    std::span<const std::string> controllers, int num_seeds,
                                    const fs::path& out_dir) {
  FORESIGHT_THROW_UNLESS(num_seeds >= 1, "num_seeds must be >= 1");
  std::vector<SweepJob> jobs;
  const fs::path root = fs::absolute(out_dir).lexically_normal();
  for (const fs::path& s : scenarios) {
    for (const std::string& c : controllers) {
      for (int seed = 1; seed <= num_seeds; ++seed) {
        SweepJob job;
        job.scenario = s.stem().string();
        job.scenario_path = fs::absolute(s).lexically_normal();
        job.controller = c;
        job.seed = seed;
        job.out_dir = root / SweepRunFolder(job.scenario, c, seed);
        jobs.push_back(std::move(job));
      }
    }
  }
  return jobs;
}

std::vector<std::string> RunArguments(const SweepJob& job, std::span<const std::string> extra) {
  std::vector<std::string> args = {"run",          job.scenario_path.string(),
                                   "--controller", job.controller,
                                   "--seed",       std::to_string(job.seed),
                                   "--out",        job.out_dir.string(),
                                   "--no-video",   "--no-plots",
                                   "--quiet"};
  args.insert(args.end(), extra.begin(), extra.end());
  return args;
}

void WriteSweepJobFiles(std::span<const SweepJob> jobs, const fs::path& dir,
                        const std::string& program, std::span<const std::string> extra) {
  fs::create_directories(dir);
  json list = json::array();
  std::string lines;
  for (const SweepJob& job : jobs) {
    list.push_back({{"scenario", job.scenario},
                    {"scenario_path", job.scenario_path.string()},
                    {"controller", job.controller},
                    {"seed", job.seed},
                    {"out_dir", job.out_dir.string()}});
    std::string line = ShellQuote(program);
    for (const std::string& a : RunArguments(job, extra)) {
      line += ' ';
      line += ShellQuote(a);
    }
    // A job's own log beside its outputs, so a failed array task can be read afterwards.
    lines += "mkdir -p " + ShellQuote(job.out_dir.string()) + " && " + line + " > " +
             ShellQuote((job.out_dir / "run.log").string()) + " 2>&1\n";
  }
  WriteFileAtomically(dir / "jobs.json", json{{"jobs", list}, {"extra", extra}}.dump(1) + "\n");
  WriteFileAtomically(dir / "jobs.txt", lines);
  const std::string jobs_txt = ShellQuote(fs::absolute(dir / "jobs.txt").string());
  const std::string script =
      "#!/bin/bash\n"
      "# One Slurm array task per line of jobs.txt (foresight sweep --emit). Submit with\n"
      "#   sbatch --array=1-" +
      std::to_string(jobs.size()) +
      " sweep.sbatch\n"
      "# and collect with: foresight sweep --collect " +
      ShellQuote(fs::absolute(dir).string()) +
      "\n"
      "#SBATCH --job-name=foresight-sweep\n"
      "#SBATCH --array=1-" +
      std::to_string(jobs.size()) +
      "\n"
      "#SBATCH --cpus-per-task=1\n"
      "#SBATCH --output=/dev/null\n"
      "set -euo pipefail\n"
      "line=$(sed -n \"${SLURM_ARRAY_TASK_ID}p\" " +
      jobs_txt +
      ")\n"
      "[ -n \"$line\" ] || { echo \"no job ${SLURM_ARRAY_TASK_ID} in jobs.txt\" >&2; exit 2; }\n"
      "exec bash -c \"$line\"\n";
  WriteFileAtomically(dir / "sweep.sbatch", script);
  fs::permissions(dir / "sweep.sbatch", fs::perms::owner_exec | fs::perms::group_exec,
                  fs::perm_options::add);
}

std::vector<SweepJob> ReadSweepJobFile(const fs::path& dir) {
  const fs::path path = dir / "jobs.json";
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "cannot read the job list (write one with foresight sweep)");
  json j;
  try {
    in >> j;
    std::vector<SweepJob> jobs;
    for (const json& e : j.at("jobs")) {
      SweepJob job;
      job.scenario = e.at("scenario").get<std::string>();
      job.scenario_path = e.at("scenario_path").get<std::string>();
      job.controller = e.at("controller").get<std::string>();
      job.seed = e.at("seed").get<int>();
      // Where the run is now: under DIR, wherever DIR was moved or copied to since (jobs.json's
      // out_dir is where it was written).
      job.out_dir = fs::absolute(dir).lexically_normal() /
                    SweepRunFolder(job.scenario, job.controller, job.seed);
      jobs.push_back(std::move(job));
    }
    return jobs;
  } catch (const json::exception& e) {
    throw InputError(path, 0, std::string("malformed job list: ") + e.what());
  }
}

RunFolderState ReadRunFolderState(const fs::path& dir, std::string* why) {
  auto say = [&](const std::string& s) {
    if (why != nullptr) *why = s;
  };
  const fs::path path = dir / "summary.json";
  std::ifstream in(path);
  if (!in) {
    say("no summary.json");
    return RunFolderState::kMissing;
  }
  try {
    const json j = json::parse(in);
    if (!j.is_object() || !j.contains("complete") || !j["complete"].is_boolean()) {
      say("summary.json has no 'complete' field");
      return RunFolderState::kBroken;
    }
    if (j["complete"].get<bool>()) return RunFolderState::kComplete;
    say(j.contains("error") && j["error"].is_string() && !j["error"].get<std::string>().empty()
            ? j["error"].get<std::string>()
            : "summary.json says complete: false");
    return RunFolderState::kIncomplete;
  } catch (const json::exception& e) {
    say(std::string("summary.json is malformed: ") + e.what());
    return RunFolderState::kBroken;
  }
}

std::span<const std::string> SweepColumns() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const Column& c : Columns()) n.push_back(c.name);
    return n;
  }();
  return names;
}

SweepRow CollectSweepRow(const SweepJob& job) {
  SweepRow row;
  row.job = job;
  row.values.assign(Columns().size(), kNaN);
  row.state = ReadRunFolderState(job.out_dir, &row.problem);
  if (row.state == RunFolderState::kMissing || row.state == RunFolderState::kBroken) return row;
  std::ifstream in(job.out_dir / "summary.json");
  const json j = json::parse(in, nullptr, false);
  if (j.is_discarded()) return row;
  for (std::size_t i = 0; i < Columns().size(); ++i) row.values[i] = NumberAt(j, Columns()[i].path);
  return row;
}

MeanInterval BootstrapMean(std::span<const double> values, int resamples, std::uint64_t seed) {
  std::vector<double> v;
  for (double x : values) {
    if (std::isfinite(x)) v.push_back(x);
  }
  MeanInterval out;
  out.count = static_cast<int>(v.size());
  if (v.empty()) {
    out.mean = out.lo = out.hi = kNaN;
    return out;
  }
  double sum = 0.0;
  for (double x : v) sum += x;
  out.mean = sum / static_cast<double>(v.size());
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::size_t> pick(0, v.size() - 1);
  std::vector<double> means(static_cast<std::size_t>(std::max(resamples, 1)));
  for (double& m : means) {
    double s = 0.0;
    for (std::size_t i = 0; i < v.size(); ++i) s += v[pick(rng)];
    m = s / static_cast<double>(v.size());
  }
  std::sort(means.begin(), means.end());
  auto at = [&](double q) {
    const double pos = q * static_cast<double>(means.size() - 1);
    const auto lo = static_cast<std::size_t>(std::floor(pos));
    const std::size_t hi = std::min(lo + 1, means.size() - 1);
    return means[lo] + (pos - static_cast<double>(lo)) * (means[hi] - means[lo]);
  };
  out.lo = at(0.025);
  out.hi = at(0.975);
  return out;
}

std::string FormatSweepCsv(std::span<const SweepRow> rows) {
  std::string out = "scenario,controller,seed,state";
  for (const std::string& c : SweepColumns()) out += "," + c;
  out += ",problem\n";
  for (const SweepRow& r : rows) {
    out += CsvField(r.job.scenario) + "," + r.job.controller + "," + std::to_string(r.job.seed) +
           "," + RunFolderStateToString(r.state);
    for (double v : r.values) {
      char text[64];
      if (std::isfinite(v)) {
        std::snprintf(text, sizeof(text), "%.6g", v);
      } else {
        text[0] = '\0';
      }
      out += std::string(",") + text;
    }
    out += ',';
    out += CsvField(r.problem);
    out += '\n';
  }
  return out;
}

std::string FormatSweepMarkdown(std::span<const SweepRow> rows, const std::string& command) {
  std::vector<std::string> controllers;
  std::set<std::string> scenarios;
  std::set<int> seeds;
  for (const SweepRow& r : rows) {
    seeds.insert(r.job.seed);
    if (std::find(controllers.begin(), controllers.end(), r.job.controller) == controllers.end())
      controllers.push_back(r.job.controller);
    scenarios.insert(r.job.scenario);
  }
  std::ostringstream md;
  md << "# Sweep\n\n";
  if (!command.empty()) md << "Command: `" << command << "`\n\n";
  int complete = 0;
  for (const SweepRow& r : rows) complete += r.state == RunFolderState::kComplete ? 1 : 0;
  md << "- Runs: " << complete << " complete of " << rows.size() << " (" << scenarios.size()
     << " scenarios x " << controllers.size() << " controllers x " << seeds.size() << " seeds)\n";
  md << "- Means over a controller's complete runs, with 95 % percentile-bootstrap intervals "
        "(2000 resamples of the runs); totals are sums over them. slowdown = t_task / t_task "
        "without the person (runs without a nominal cycle have none).\n\n";

  const std::vector<std::pair<std::string, std::string>> totals = {
      {"cycles", "cycles"},
      {"n_contact", "contacts"},
      {"n_contact_critical", "critical contacts"},
      {"n_pstop", "stops"}};
  const std::vector<std::pair<std::string, std::string>> means = {
      {"cycles", "cycles"},
      {"slowdown", "slowdown"},
      {"d_min", "d_min [m]"},
      {"t_unsafe", "t_unsafe [s]"},
      {"t_violation_moving", "t_violation_moving [s]"},
      {"t_intrusion_stopped", "t_intrusion_stopped [s]"},
      {"n_pstop", "stops"}};
  md << "## Per controller\n\n| controller | runs |";
  for (const auto& t : totals) md << " " << t.second << " (total) |";
  for (const auto& m : means) md << " " << m.second << " |";
  md << "\n|---|---|";
  for (std::size_t i = 0; i < totals.size() + means.size(); ++i) md << "---|";
  md << "\n";
  for (const std::string& c : controllers) {
    std::vector<const SweepRow*> mine;
    int all = 0;
    for (const SweepRow& r : rows) {
      if (r.job.controller != c) continue;
      ++all;
      if (r.state == RunFolderState::kComplete) mine.push_back(&r);
    }
    md << "| " << c << " | " << mine.size() << "/" << all << " |";
    for (const auto& t : totals) {
      const int i = ColumnIndex(t.first);
      double sum = 0.0;
      for (const SweepRow* r : mine) sum += std::isfinite(r->values[i]) ? r->values[i] : 0.0;
      md << " " << Fixed(sum, 0) << " |";
    }
    for (const auto& m : means) {
      const int i = ColumnIndex(m.first);
      std::vector<double> v;
      for (const SweepRow* r : mine) v.push_back(r->values[i]);
      const MeanInterval mi = BootstrapMean(v);
      if (mi.count == 0) {
        md << " - |";
      } else {
        md << " " << Fixed(mi.mean, 2) << " [" << Fixed(mi.lo, 2) << ", " << Fixed(mi.hi, 2)
           << "] |";
      }
    }
    md << "\n";
  }

  // Where gp did worse than another mode on the same scenario and seed.
  std::map<std::pair<std::string, int>, std::map<std::string, const SweepRow*>> by_case;
  for (const SweepRow& r : rows) {
    if (r.state == RunFolderState::kComplete)
      by_case[{r.job.scenario, r.job.seed}][r.job.controller] = &r;
  }
  std::vector<std::string> losses;
  int compared = 0;  // pairs of a complete gp run and a complete run of another mode
  const int cycles = ColumnIndex("cycles"), contacts = ColumnIndex("n_contact"),
            unsafe = ColumnIndex("t_unsafe"), moving = ColumnIndex("t_violation_moving");
  for (const auto& [key, runs] : by_case) {
    const auto gp = runs.find("gp");
    if (gp == runs.end()) continue;
    const std::vector<double>& g = gp->second->values;
    for (const auto& [mode, run] : runs) {
      if (mode == "gp") continue;
      ++compared;
      const std::vector<double>& o = run->values;
      std::string what;
      if (g[cycles] < o[cycles])
        what += "fewer cycles (" + Fixed(g[cycles], 0) + " vs " + Fixed(o[cycles], 0) + ")";
      if (g[contacts] > o[contacts])
        what += std::string(what.empty() ? "" : "; ") + "more contacts (" + Fixed(g[contacts], 0) +
                " vs " + Fixed(o[contacts], 0) + ")";
      if (g[unsafe] > o[unsafe] + 1e-9)
        what += std::string(what.empty() ? "" : "; ") + "longer t_unsafe (" + Fixed(g[unsafe], 2) +
                " vs " + Fixed(o[unsafe], 2) + " s)";
      if (g[moving] > o[moving] + 1e-9)
        what += std::string(what.empty() ? "" : "; ") + "longer t_violation_moving (" +
                Fixed(g[moving], 2) + " vs " + Fixed(o[moving], 2) + " s)";
      if (!what.empty()) {
        losses.push_back("| " + key.first + " | " + std::to_string(key.second) + " | " + mode +
                         " | " + what + " |");
      }
    }
  }
  md << "\n## Where gp did worse than another mode (same scenario and seed)\n\n";
  if (!controllers.empty() &&
      std::find(controllers.begin(), controllers.end(), "gp") == controllers.end()) {
    md << "`gp` is not among the sweep's controllers (";
    for (std::size_t i = 0; i < controllers.size(); ++i) md << (i ? ", " : "") << controllers[i];
    md << "): nothing to compare.\n";
  } else if (losses.empty()) {
    if (by_case.empty()) {
      md << "Nowhere (no complete runs).\n";
    } else if (compared == 0) {
      md << "Nothing to compare: no scenario and seed has both a complete gp run and a complete "
            "run of another mode.\n";
    } else {
      md << "Nowhere.\n";
    }
  } else {
    md << "`none` ignores the person and `oracle` knows the future: losing cycles to them is "
          "expected.\n\n| scenario | seed | other mode | gp did worse |\n|---|---|---|---|\n";
    for (const std::string& l : losses) md << l << "\n";
  }
  std::vector<const SweepRow*> failed;
  for (const SweepRow& r : rows) {
    if (r.state != RunFolderState::kComplete) failed.push_back(&r);
  }
  if (!failed.empty()) {
    md << "\n## Runs not complete (left out above)\n\n| scenario | controller | seed | state | "
          "problem |\n|---|---|---|---|---|\n";
    for (const SweepRow* r : failed) {
      md << "| " << r->job.scenario << " | " << r->job.controller << " | " << r->job.seed << " | "
         << RunFolderStateToString(r->state) << " | " << r->problem << " ("
         << r->job.out_dir.string() << ") |\n";
    }
  }
  return md.str();
}

SweepTables CollectSweep(std::span<const SweepJob> jobs, const fs::path& dir,
                         const std::string& command) {
  SweepTables out;
  out.rows.reserve(jobs.size());
  for (const SweepJob& job : jobs) out.rows.push_back(CollectSweepRow(job));
  out.markdown = FormatSweepMarkdown(out.rows, command);
  WriteFileAtomically(dir / "sweep.csv", FormatSweepCsv(out.rows));
  WriteFileAtomically(dir / "sweep.md", out.markdown);
  return out;
}

}  // namespace foresight::sim
