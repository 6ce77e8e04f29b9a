// `foresight compare SCENARIO --controllers A,B[,C[,D]] --out DIR [--data DIR] [--no-plots]
// [--quiet] [--seed N] [--model FILE | --no-predictor]`: runs the scenario once per controller (2
// to 4 of the five modes, each once) with one seed (the scenario's, or --seed), each into
// DIR/<controller>/ through the same code as `foresight run` (run_command.h: every run folder is
// a complete run folder, with its own lock, summary.json, log.csv, video.mp4, timeline.png and
// report.html), then writes
//
//   compare.mp4   the runs' videos side by side (2 or 3 in a row, 4 in a 2 x 2 grid), each panel
//                 under a label row with its controller's name (ffmpeg's drawtext with a Debian
//                 font; without either, no label row: each run's own overlay names its
//                 controller). Same camera, size and frame count as the runs' videos (the runs
//                 share the scenario); panels are scaled down if the grid would exceed 4096 px.
//   compare.md    one row per controller: cycles (nominal), slowdown, d_min, t_unsafe,
//   compare.json  t_violation_moving, t_intrusion_stopped, protective stops, contacts, rtf, read
//                 back from each run's summary.json (compare.json keeps the values as they are).
//
// Every input is checked before anything is written (scenario, controller list, gp without the
// GP): exit code 2. DIR is owned like a run folder (run_folder.h): its lock file is held for
// the whole comparison, and a previous comparison's compare.* outputs (and their temporary files)
// are removed before the first run, so a failed video never leaves an old compare.mp4 beside a
// new table. A run whose video failed (no ffmpeg) does not stop the others; the table is still
// written, the side-by-side video is not, and the exit code is 1, as `foresight run` exits
// without ffmpeg. Ctrl-C (or SIGTERM) ends the current run cleanly (its folder complete: false)
// and the comparison with exit code 130 (143), writing no table.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "commands.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/sim/run_folder.h"
#include "foresight/sim/sweep.h"
#include "run_command.h"
#include "stop_signals.h"

extern char** environ;

namespace foresight::cli {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kMinControllers = 2;
constexpr int kMaxControllers = 4;
/// The largest frame side the side-by-side video gets (H.264 level limits aside, wider frames
/// play badly in browsers and players).
constexpr int kMaxVideoSide = 4096;
constexpr const char* kCompareOutputs[] = {"compare.mp4", "compare.md", "compare.json"};
/// Fonts of Debian's fonts-dejavu-core / fonts-liberation, in order of preference; none is
/// downloaded or shipped.
constexpr const char* kLabelFonts[] = {
    "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Bold.ttf",
    "/usr/share/fonts/truetype/liberation2/LiberationSans-Bold.ttf",
};

struct CompareOptions {
  RunCommandOptions run;    ///< scenario, out, data, plots, quiet, model, no_predictor
  std::string controllers;  ///< "reactive,gp"
};

std::string JoinNames(const std::vector<std::string>& names) {
  std::string s;
  for (const std::string& n : names) s += (s.empty() ? "" : ", ") + n;
  return s;
}

/// "a: why, b: other" or, when every one has the same reason (no ffmpeg), "a, b: why".
std::string DescribeProblems(const std::vector<std::pair<std::string, std::string>>& problems) {
  const bool same = std::all_of(problems.begin(), problems.end(),
                                [&](const auto& p) { return p.second == problems[0].second; });
  std::string s;
  for (const auto& [who, why] : problems) {
    s += (s.empty() ? "" : ", ") + who + (same ? "" : ": " + why);
  }
  return same ? s + ": " + problems[0].second : s;
}

/// The --controllers list (sim::ParseControllerList) with compare's count. @throws InputError
std::vector<std::string> ParseControllers(const std::string& list) {
  const std::vector<std::string> names = sim::ParseControllerList(list);
  const std::string flag = "--controllers '" + list + "'";
  const int n = static_cast<int>(names.size());
  if (n < kMinControllers || n > kMaxControllers) {
    throw InputError(flag + ": " + std::to_string(n) + " controller" + (n == 1 ? "" : "s") +
                     "; compare takes 2 to 4, separated by commas (e.g. reactive,gp)");
  }
  return names;
}

/// Call with DIR's lock held. @throws InputError naming a file that cannot be removed
std::vector<std::string> RemovePreviousCompareOutputs(const fs::path& dir) {
  return sim::RemovePreviousOutputs(dir, kCompareOutputs, "a previous comparison's output");
}

/// The exit status and the combined stdout and stderr of a program run to its end.
struct ProgramOutput {
  bool started = false;
  std::string start_error;  ///< why it could not be started
  int exit_code = -1;       ///< -1 if killed by a signal
  std::string output;
};

ProgramOutput RunProgram(std::vector<std::string> args) {
  ProgramOutput result;
  int fds[2];
  if (::pipe(fds) != 0) {
    result.start_error = std::string("pipe() failed: ") + std::strerror(errno);
    return result;
  }
  ::fcntl(fds[0], F_SETFD, FD_CLOEXEC);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addclose(&actions, fds[1]);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    result.start_error = "cannot start '" + args[0] + "' (" + std::strerror(rc) +
                         "): is ffmpeg installed and on PATH? (Debian: apt-get install ffmpeg)";
    return result;
  }
  result.started = true;
  char buffer[4096];
  while (true) {
    const ssize_t n = ::read(fds[0], buffer, sizeof(buffer));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    result.output.append(buffer, static_cast<std::size_t>(n));
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  return result;
}

std::string LastLine(const std::string& text) {
  const std::size_t end = text.find_last_not_of("\r\n");
  if (end == std::string::npos) return "";
  const std::size_t begin = text.rfind('\n', end);
  return text.substr(begin == std::string::npos ? 0 : begin + 1,
                     end + 1 - (begin == std::string::npos ? 0 : begin + 1));
}

int RoundDownEven(double v) { return std::max(2, static_cast<int>(std::floor(v / 2.0)) * 2); }

/// The side-by-side video's geometry and how its labels are drawn.
struct CompareVideo {
  int columns = 2, rows = 1;
  int panel_width = 0, panel_height = 0;  ///< one run's picture as it appears [px]
  int label_height = 0;                   ///< the label row above each panel (0: none) [px]
  int font_size = 0;                      ///< [px]
  bool scaled = false;                    ///< panels smaller than the runs' videos
  std::string font;                       ///< empty: no labels
  std::string labels_note;                ///< why there are no labels
  int width() const { return columns * panel_width; }
  int height() const { return rows * (panel_height + label_height); }
};

/// A label row is 7.5 % of the panel's height (a readable line of text at 240 px and up).
CompareVideo PlanCompareVideo(int count, int width, int height, const std::string& ffmpeg) {
  CompareVideo v;
  v.columns = count == 4 ? 2 : count;
  v.rows = count == 4 ? 2 : 1;
  // drawtext needs an ffmpeg built with libfreetype and a font file; Debian's has the first.
  const ProgramOutput filters = RunProgram({ffmpeg, "-hide_banner", "-filters"});
  if (!filters.started || filters.output.find(" drawtext ") == std::string::npos) {
    v.labels_note = "ffmpeg has no drawtext filter";
  } else {
    for (const char* font : kLabelFonts) {
      std::error_code ec;
      if (fs::exists(font, ec)) {
        v.font = font;
        break;
      }
    }
    if (v.font.empty())
      v.labels_note = "no font under /usr/share/fonts (apt install fonts-dejavu-core)";
  }
  const auto label_for = [&](int panel_height) {
    return v.font.empty() ? 0 : RoundDownEven(std::max(20.0, 0.075 * panel_height) + 1.0);
  };
  v.panel_width = width;
  v.panel_height = height;
  v.label_height = label_for(height);
  const double scale = std::min({1.0, static_cast<double>(kMaxVideoSide) / v.width(),
                                 static_cast<double>(kMaxVideoSide) / v.height()});
  if (scale < 1.0) {
    v.scaled = true;
    v.panel_width = RoundDownEven(width * scale);
    v.panel_height = RoundDownEven(height * scale);
    v.label_height = label_for(v.panel_height);
    while (v.height() > kMaxVideoSide) v.panel_height -= 2;
  }
  v.font_size = static_cast<int>(std::lround(0.68 * v.label_height));
  return v;
}

/// Encodes dir/compare.mp4 from the runs' videos; false with *error on failure.
bool WriteCompareVideo(const fs::path& dir, const std::vector<std::string>& controllers,
                       const CompareVideo& v, const std::string& ffmpeg, std::string* error) {
  // -xerror: a failed trailer write (disk full) must fail, not leave a truncated compare.mp4.
  std::vector<std::string> args = {ffmpeg, "-nostdin", "-xerror", "-y", "-loglevel", "error"};
  for (const std::string& c : controllers) {
    args.insert(args.end(), {"-i", (dir / c / "video.mp4").string()});
  }
  std::string graph;
  std::string stack_inputs;
  for (std::size_t i = 0; i < controllers.size(); ++i) {
    std::string chain = "[" + std::to_string(i) + ":v]setpts=PTS-STARTPTS";
    if (v.scaled) {
      chain += ",scale=" + std::to_string(v.panel_width) + ":" + std::to_string(v.panel_height);
    }
    if (v.label_height > 0) {
      const std::string l = std::to_string(v.label_height);
      // drawtext's y is the top of this text's own glyphs (max_glyph_a is its ascent), so the
      // baseline is placed explicitly: the same in every panel whatever the letters ("gp" has
      // no ascenders), with capitals (0.7 em) centred in the row. The names are plain [a-z_] and
      // the font paths have no ':' or quote: nothing to escape.
      const int baseline = static_cast<int>(std::lround((v.label_height + 0.7 * v.font_size) / 2));
      chain += ",pad=iw:ih+" + l + ":0:" + l + ":color=0x202428,drawtext=fontfile='" + v.font +
               "':text='" + controllers[i] +
               "':fontcolor=white:fontsize=" + std::to_string(v.font_size) +
               ":x=(w-text_w)/2:y=" + std::to_string(baseline) + "-max_glyph_a";
    }
    const std::string label = "[p" + std::to_string(i) + "]";
    graph += chain + label + ";";
    stack_inputs += label;
  }
  const std::string n = std::to_string(controllers.size());
  if (v.rows == 1) {
    graph += stack_inputs + "hstack=inputs=" + n + "[out]";
  } else {
    graph += stack_inputs + "xstack=inputs=4:layout=0_0|w0_0|0_h0|w0_h0[out]";
  }
  const fs::path final_path = dir / "compare.mp4";
  fs::path temp = final_path;
  temp += ".tmp." + std::to_string(::getpid()) + ".mp4";
  args.insert(args.end(), {"-filter_complex", graph, "-map", "[out]", "-an", "-c:v", "libx264",
                           "-preset", "veryfast", "-crf", "23", "-pix_fmt", "yuv420p", "-movflags",
                           "+faststart", "-f", "mp4", temp.string()});
  const ProgramOutput run = RunProgram(args);
  std::error_code ec;
  if (!run.started) {
    *error = run.start_error;
    return false;
  }
  if (run.exit_code != 0) {
    fs::remove(temp, ec);
    *error = "ffmpeg failed (" +
             (run.exit_code >= 0 ? "exit status " + std::to_string(run.exit_code)
                                 : std::string("killed by a signal")) +
             ")" + (LastLine(run.output).empty() ? "" : ": " + LastLine(run.output));
    return false;
  }
  fs::rename(temp, final_path, ec);
  if (ec) {
    fs::remove(temp, ec);
    *error = "cannot rename " + temp.string() + " to " + final_path.string() + ": " + ec.message();
    return false;
  }
  return true;
}

/// A number of summary.json as the table shows it: integers as they are, others with format;
/// null (an infinite slowdown, say) and a missing key as such.
std::string FormatNumber(const json& value, const char* format) {
  if (!value.is_number()) return value.is_null() ? "null" : "-";
  char buffer[64];
  if (value.is_number_integer()) {
    std::snprintf(buffer, sizeof(buffer), "%lld", value.get<long long>());
  } else {
    std::snprintf(buffer, sizeof(buffer), format, value.get<double>());
  }
  return buffer;
}

/// summary[key], or a string (shown as "-") if the summary has no such key.
const json& Key(const json& summary, const char* key) {
  static const json missing = "missing";
  const auto it = summary.find(key);
  return it == summary.end() ? missing : *it;
}

/// The table's values, as summary.json has them (compare.json copies them unrounded).
constexpr const char* kTableKeys[] = {
    "task_cycles",        "cycles_nominal",      "slowdown", "d_min",     "t_unsafe",
    "t_violation_moving", "t_intrusion_stopped", "n_pstop",  "n_contact", "rtf"};

constexpr const char* kTableHeader =
    "| controller | cycles (nominal) | slowdown | d_min [m] | t_unsafe [s] | "
    "t_violation_moving [s] | t_intrusion_stopped [s] | protective stops | contacts | rtf |\n"
    "|---|---|---|---|---|---|---|---|---|---|\n";

std::string MarkdownRow(const std::string& controller, const json& s) {
  const json& slowdown = Key(s, "slowdown");
  std::string row =
      "| " + controller + " | " + FormatNumber(Key(s, "task_cycles"), "%g") + " (" +
      FormatNumber(Key(s, "cycles_nominal"), "%g") + ") | " +
      (slowdown.is_null() ? std::string("never moved") : FormatNumber(slowdown, "%.2f")) + " | " +
      FormatNumber(Key(s, "d_min"), "%.3f");
  for (const char* key : {"t_unsafe", "t_violation_moving", "t_intrusion_stopped"}) {
    row += " | " + FormatNumber(Key(s, key), "%.2f");
  }
  row += " | " + FormatNumber(Key(s, "n_pstop"), "%g") + " | " +
         FormatNumber(Key(s, "n_contact"), "%g") + " | " + FormatNumber(Key(s, "rtf"), "%.1f") +
         " |";
  if (Key(s, "complete") != json(true)) row += " INCOMPLETE";
  return row;
}

json LoadSummary(const fs::path& path) {
  const std::string text = ReadFile(path);
  json j = json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    throw std::runtime_error(path.string() + ": not a JSON object");
  }
  return j;
}

void RunCompareCommand(const CompareOptions& options) {
  const std::vector<std::string> controllers = ParseControllers(options.controllers);
  const fs::path dir = options.run.out;
  // Every run is prepared before the first starts: a bad scenario or a gp without the GP is
  // an input error that writes nothing.
  std::vector<RunCommandOptions> run_options;
  std::vector<PreparedRun> prepared;
  for (const std::string& c : controllers) {
    RunCommandOptions o = options.run;
    o.controller = c;
    o.out = (dir / c).string();
    o.no_video = false;
    try {
      prepared.push_back(PrepareRun(o));
    } catch (const InputError& e) {
      throw InputError(std::string(e.what()) + " (controller " + c + ")");
    }
    // The side-by-side video is the point of a comparison.
    prepared.back().scenario.recording.video = true;
    run_options.push_back(std::move(o));
  }
  const sim::Scenario& scenario = prepared.front().scenario;

  sim::RunFolderLock lock(dir);
  const int n = static_cast<int>(controllers.size());
  std::printf("compare %s: %d controllers (%s), seed %llu, %.2f s, into %s\n",
              scenario.name.c_str(), n, JoinNames(controllers).c_str(),
              static_cast<unsigned long long>(scenario.seed), scenario.data.duration,
              dir.string().c_str());
  for (const std::string& name : RemovePreviousCompareOutputs(dir)) {
    std::printf("compare: removed the previous comparison's %s\n", name.c_str());
  }
  std::vector<std::pair<std::string, std::string>> video_problems;  // controller, why
  std::vector<std::string> incomplete;
  for (int i = 0; i < n; ++i) {
    std::printf("compare: run %d/%d %s -> %s\n", i + 1, n, controllers[i].c_str(),
                run_options[i].out.c_str());
    std::fflush(stdout);
    RunOutcome outcome;
    try {
      outcome = RunPrepared(prepared[i], run_options[i]);
    } catch (const InputError& e) {
      throw InputError(std::string(e.what()) + " (compare: run " + std::to_string(i + 1) + "/" +
                       std::to_string(n) + " " + controllers[i] + ")");
    } catch (const std::exception& e) {
      throw std::runtime_error(std::string(e.what()) + " (compare: run " + std::to_string(i + 1) +
                               "/" + std::to_string(n) + " " + controllers[i] + ")");
    }
    if (outcome.interrupted) {
      std::printf("compare: interrupted during run %d/%d %s; no comparison written\n", i + 1, n,
                  controllers[i].c_str());
      lock.Release();
      std::exit(StopExitCode(outcome.stop_signal));
    }
    const sim::RunSummary& s = outcome.summary;
    if (!s.video_written) video_problems.push_back({controllers[i], s.video_error});
    if (!s.complete) incomplete.push_back(controllers[i] + ": " + s.error);
  }

  std::vector<json> summaries;
  for (const std::string& c : controllers)
    summaries.push_back(LoadSummary(dir / c / "summary.json"));

  // The side-by-side video. The runs' videos share the scenario's size, fps and duration; a frame
  // count that differs anyway (an incomplete run) would desynchronise the panels.
  std::string video_error;
  CompareVideo video;
  int frames = -1;
  if (!video_problems.empty()) {
    video_error =
        std::string(video_problems.size() > 1 ? "no video from runs " : "no video from run ") +
        DescribeProblems(video_problems);
  } else {
    for (std::size_t i = 0; i < summaries.size(); ++i) {
      const json& f = summaries[i]["video"]["frames"];
      const int count = f.is_number_integer() ? f.get<int>() : -1;
      if (i == 0) {
        frames = count;
      } else if (count != frames) {
        video_error = "the runs' videos have different frame counts (" + controllers[0] + ": " +
                      std::to_string(frames) + ", " + controllers[i] + ": " +
                      std::to_string(count) + ")";
      }
    }
  }
  const std::string ffmpeg = "ffmpeg";
  if (video_error.empty()) {
    video = PlanCompareVideo(n, scenario.recording.width, scenario.recording.height, ffmpeg);
    if (!video.labels_note.empty()) {
      std::printf("compare: no label row (%s); each run's overlay names its controller\n",
                  video.labels_note.c_str());
    }
    std::printf("compare: encoding compare.mp4 (%dx%d, %d panels of %dx%d)\n", video.width(),
                video.height(), n, video.panel_width, video.panel_height);
    std::fflush(stdout);
    WriteCompareVideo(dir, controllers, video, ffmpeg, &video_error);
  }
  const bool video_written = video_error.empty();

  // The table.
  json doc = {{"scenario", scenario.source.string()},
              {"name", scenario.name},
              {"seed", scenario.seed},
              {"duration", scenario.data.duration},
              {"controllers", controllers}};
  json rows = json::array();
  for (std::size_t i = 0; i < controllers.size(); ++i) {
    json row = {{"controller", controllers[i]}, {"dir", controllers[i]}};
    for (const char* key : kTableKeys) {
      if (summaries[i].contains(key)) row[key] = summaries[i][key];
    }
    row["complete"] = summaries[i].value("complete", false);
    rows.push_back(row);
  }
  doc["runs"] = rows;
  json video_json = {{"path", "compare.mp4"}, {"written", video_written}, {"error", video_error}};
  if (video_written) {
    video_json.update({{"width", video.width()},
                       {"height", video.height()},
                       {"columns", video.columns},
                       {"rows", video.rows},
                       {"panel_width", video.panel_width},
                       {"panel_height", video.panel_height},
                       {"label_height", video.label_height},
                       {"labels", video.font.empty() ? "none" : "drawtext"},
                       {"frames", frames},
                       {"fps", scenario.recording.fps}});
  }
  doc["video"] = video_json;

  std::string md = "# foresight compare: " + scenario.name + "\n\n";
  md += "Scenario `" + scenario.source.string() + "`, seed " + std::to_string(scenario.seed) +
        ", the same person under each controller. Each run's folder (summary.json, log.csv, "
        "video.mp4, timeline.png, report.html, as `foresight run` writes them) is beside this "
        "file: ";
  for (std::size_t i = 0; i < controllers.size(); ++i) {
    md += (i ? ", `" : "`") + controllers[i] + "/`";
  }
  md += ". ";
  md += video_written ? "The runs side by side: `compare.mp4`.\n\n"
                      : "No side-by-side video: " + video_error + ".\n\n";
  std::string table = kTableHeader;
  for (std::size_t i = 0; i < controllers.size(); ++i) {
    table += MarkdownRow(controllers[i], summaries[i]) + "\n";
  }
  md += table;
  md +=
      "\nCycles: task cycles completed, of the nominal count (the same plan without the person) "
      "in brackets. Slowdown: time over the path time reached (1 at full speed). t_unsafe: "
      "moving time that was not hindsight-safe; t_violation_moving / t_intrusion_stopped: the "
      "ISO separation violation while the robot moved / stood. rtf: simulated over wall time.\n";
  WriteFileAtomically(dir / "compare.json", doc.dump(2) + "\n");
  WriteFileAtomically(dir / "compare.md", md);

  std::string run_dirs;
  for (const std::string& c : controllers) {
    run_dirs += (run_dirs.empty() ? "" : ", ") + (dir / c).string();
  }
  const std::string video_note = video_written ? "compare.mp4 (" + std::to_string(video.width()) +
                                                     "x" + std::to_string(video.height()) + ", " +
                                                     std::to_string(frames) + " frames), "
                                               : std::string();
  std::printf("\n%s\ncompare: outputs in %s: %scompare.md, compare.json; runs in %s\n",
              table.c_str(), dir.string().c_str(), video_note.c_str(), run_dirs.c_str());
  std::fflush(stdout);
  lock.Release();
  if (!video_written) throw std::runtime_error("compare.mp4 not made: " + video_error);
  if (!incomplete.empty()) throw std::runtime_error("runs incomplete: " + JoinNames(incomplete));
}

}  // namespace

void SetupCompareCommand(CLI::App& app) {
  auto options = std::make_shared<CompareOptions>();
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "Run a scenario under 2 to 4 controllers (same seed), each into --out/<controller>/ as "
      "'foresight run' does, and write compare.mp4 (the videos side by side, labelled), "
      "compare.md and compare.json (one row per controller)");
  cmd->add_option("scenario", options->run.scenario, "Scenario YAML file")
      ->required()
      ->check(CLI::ExistingFile);
  // No CLI11 check: a bad list is our InputError (exit code 2, the problem named).
  cmd->add_option("--controllers", options->controllers,
                  "2 to 4 controller modes separated by commas, each once, in panel order (left "
                  "to right, then top to bottom): none, reactive, constant_velocity, gp, oracle")
      ->required();
  cmd->add_option("--out", options->run.out,
                  "Output directory (created if missing), owned like a run folder (lock file "
                  ".foresight.lock; a folder another foresight command holds is refused with exit "
                  "code 2). A previous comparison's compare.mp4, compare.md, compare.json are "
                  "removed before the first run; each run writes its own <controller>/ folder; "
                  "other files are left alone")
      ->required();
  AddSharedRunFlags(cmd, &options->run);
  cmd->footer(
      "The video needs ffmpeg (with libx264); without it the runs and the table are still "
      "written and the exit code is 1. Panels are scaled down so that the frame stays within "
      "4096 x 4096 pixels; each has a label row with its controller's name (ffmpeg drawtext and "
      "a font under /usr/share/fonts), and the run's own overlay shows its state and alpha.");
  cmd->callback([options]() { RunCompareCommand(*options); });
}

}  // namespace foresight::cli
