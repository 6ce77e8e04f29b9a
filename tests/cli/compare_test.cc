// Tests `foresight compare` (issue 14, side by side) through the real executable on
// scenarios/smoke.yaml: every run gets a complete run folder of its own, compare.mp4 has the
// runs' panels side by side (width = the panels' widths, the runs' frame count), compare.md and
// compare.json hold one row per controller with the numbers of each run's summary.json, wide
// panels are scaled within 4096 px, a missing ffmpeg still writes the runs and the table (exit
// 1) and removes a previous comparison's video, and bad input exits 2 naming the problem before
// anything is written.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli_test_util.h"

namespace foresight {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::ReadBytes;
using testing::RunForesight;

using testing::DataFlag;
using testing::Quote;
using testing::SmokeScenario;

bool HaveDrawtext() {
  return std::system("ffmpeg -hide_banner -filters 2>/dev/null | grep -q ' drawtext '") == 0;
}

/// ffprobe's width, height and decoded frame count of a video's first stream.
struct VideoProbe {
  int width = -1, height = -1, frames = -1;
  std::string codec, pix_fmt;
};

VideoProbe Probe(const fs::path& video) {
  const fs::path out = video.parent_path() / (video.filename().string() + ".probe");
  const std::string cmd =
      "ffprobe -v error -count_frames -select_streams v:0 -show_entries "
      "stream=width,height,nb_read_frames,codec_name,pix_fmt -of json " +
      Quote(video) + " >" + Quote(out) + " 2>&1";
  VideoProbe p;
  if (std::system(cmd.c_str()) != 0) return p;
  const json j = json::parse(ReadBytes(out), nullptr, false);
  fs::remove(out);
  if (j.is_discarded() || j["streams"].empty()) return p;
  const json& s = j["streams"][0];
  p.width = s.value("width", -1);
  p.height = s.value("height", -1);
  p.frames = std::stoi(s.value("nb_read_frames", std::string("-1")));
  p.codec = s.value("codec_name", "");
  p.pix_fmt = s.value("pix_fmt", "");
  return p;
}

/// The cells of compare.md's row for controller (empty if there is none; fails on two).
std::vector<std::string> TableRow(const std::string& md, const std::string& controller) {
  std::vector<std::string> cells;
  std::istringstream lines(md);
  std::string line;
  int found = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("| " + controller + " |", 0) != 0) continue;
    ++found;
    cells.clear();
    std::size_t begin = 1;
    for (std::size_t bar = line.find('|', begin); bar != std::string::npos;
         bar = line.find('|', begin)) {
      std::string cell = line.substr(begin, bar - begin);
      cell.erase(0, cell.find_first_not_of(' '));
      cell.erase(cell.find_last_not_of(' ') + 1);
      cells.push_back(cell);
      begin = bar + 1;
    }
  }
  EXPECT_LE(found, 1) << controller << " has " << found << " rows";
  return cells;
}

std::string Format(const char* format, double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, v);
  return buffer;
}

int CountTableRows(const std::string& md) {
  std::istringstream lines(md);
  std::string line;
  int rows = 0;
  while (std::getline(lines, line)) {
    if (line.rfind("| ", 0) == 0 && line.rfind("| controller |", 0) != 0) ++rows;
  }
  return rows;
}

/// scenarios/smoke.yaml, shorter and with another frame size, as dir/short.yaml.
fs::path WriteShortSmoke(const fs::path& dir, const std::string& duration, int width, int height) {
  std::string yaml = ReadBytes(testing::SourceDir() / "scenarios/smoke.yaml");
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{
           {"duration: 3.0", "duration: " + duration},
           {"width: 320", "width: " + std::to_string(width)},
           {"height: 240", "height: " + std::to_string(height)}}) {
    const std::size_t at = yaml.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) yaml.replace(at, from.size(), to);
  }
  const fs::path path = dir / "short.yaml";
  std::ofstream(path) << yaml;
  return path;
}

// The three checks of one comparison (two smoke runs with video: the costly part, so run once;
// one TEST, since ctest runs every TEST in a process of its own).
void CheckRunFolders(const fs::path& dir, const testing::ProgramResult& result) {
  EXPECT_NE(result.output.find("compare: run 1/2 reactive -> " + (dir / "reactive").string()),
            std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find("compare: run 2/2 gp -> " + (dir / "gp").string()),
            std::string::npos);
  // timeline.png comes from the same code (RunPrepared) and is tested with `foresight run`
  // (report_test.cc); --no-plots here keeps the test short.
  const std::vector<std::string> files = {"summary.json", "log.csv", "video.mp4", "scenario.yaml",
                                          "report.html"};
  for (const std::string c : {"reactive", "gp"}) {
    for (const std::string& f : files) EXPECT_TRUE(fs::exists(dir / c / f)) << c << "/" << f;
    const json summary = testing::LoadJson(dir / c / "summary.json");
    EXPECT_EQ(summary["controller_mode"], c);
    EXPECT_EQ(summary["complete"], true);
    EXPECT_FALSE(fs::exists(dir / c / ".foresight.lock"));
  }
  // The same scenario and seed: the resolved scenarios differ only in the controller mode.
  std::string reactive = ReadBytes(dir / "reactive" / "scenario.yaml");
  const std::string gp = ReadBytes(dir / "gp" / "scenario.yaml");
  const std::size_t at = reactive.find("  mode: reactive\n");
  ASSERT_NE(at, std::string::npos);
  reactive.replace(at, std::string("  mode: reactive\n").size(), "  mode: gp\n");
  EXPECT_EQ(reactive, gp);
  EXPECT_FALSE(fs::exists(dir / ".foresight.lock"));
}

void CheckSideBySideVideo(const fs::path& dir, const testing::ProgramResult& result) {
  const VideoProbe run = Probe(dir / "reactive" / "video.mp4");
  const VideoProbe side = Probe(dir / "compare.mp4");
  ASSERT_EQ(run.width, 320);
  ASSERT_EQ(run.frames, 75);
  const json video = testing::LoadJson(dir / "compare.json")["video"];
  EXPECT_EQ(video["written"], true);
  EXPECT_EQ(side.width, 2 * run.width);
  EXPECT_EQ(side.height, run.height + video["label_height"].get<int>());
  EXPECT_EQ(side.frames, run.frames);
  EXPECT_EQ(side.frames, Probe(dir / "gp" / "video.mp4").frames);
  EXPECT_EQ(side.codec, "h264");
  EXPECT_EQ(side.pix_fmt, "yuv420p");
  EXPECT_EQ(video["width"], side.width);
  EXPECT_EQ(video["height"], side.height);
  EXPECT_EQ(video["frames"], side.frames);
  if (HaveDrawtext()) {
    EXPECT_EQ(video["labels"], "drawtext");
    EXPECT_GE(video["label_height"].get<int>(), 20);
  }
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos) << entry.path();
  }
  EXPECT_NE(result.output.find("compare.mp4 (640x"), std::string::npos) << result.output;
}

void CheckTable(const fs::path& dir) {
  const std::string md = ReadBytes(dir / "compare.md");
  const json doc = testing::LoadJson(dir / "compare.json");
  EXPECT_NE(md.find("| controller | cycles (nominal) | slowdown | d_min [m] | t_unsafe [s] | "
                    "t_violation_moving [s] | t_intrusion_stopped [s] | protective stops | "
                    "contacts | rtf |"),
            std::string::npos)
      << md;
  EXPECT_EQ(CountTableRows(md), 2) << md;
  ASSERT_EQ(doc["runs"].size(), 2u);
  EXPECT_EQ(doc["seed"], 1);
  const std::vector<std::string> controllers = {"reactive", "gp"};
  for (std::size_t i = 0; i < controllers.size(); ++i) {
    const std::string& c = controllers[i];
    const json s = testing::LoadJson(dir / c / "summary.json");
    const std::vector<std::string> row = TableRow(md, c);
    ASSERT_EQ(row.size(), 10u) << c << "\n" << md;
    EXPECT_EQ(row[1], std::to_string(s["task_cycles"].get<int>()) + " (" +
                          std::to_string(s["cycles_nominal"].get<int>()) + ")");
    EXPECT_EQ(row[2], s["slowdown"].is_null() ? "never moved"
                                              : Format("%.2f", s["slowdown"].get<double>()));
    EXPECT_EQ(row[3], Format("%.3f", s["d_min"].get<double>()));
    EXPECT_EQ(row[4], Format("%.2f", s["t_unsafe"].get<double>()));
    EXPECT_EQ(row[5], Format("%.2f", s["t_violation_moving"].get<double>()));
    EXPECT_EQ(row[6], Format("%.2f", s["t_intrusion_stopped"].get<double>()));
    EXPECT_EQ(row[7], std::to_string(s["n_pstop"].get<int>()));
    EXPECT_EQ(row[8], std::to_string(s["n_contact"].get<int>()));
    EXPECT_EQ(row[9], Format("%.1f", s["rtf"].get<double>()));
    // compare.json keeps the values unrounded.
    const json& r = doc["runs"][i];
    EXPECT_EQ(r["controller"], c);
    for (const char* key :
         {"task_cycles", "cycles_nominal", "slowdown", "d_min", "t_unsafe", "t_violation_moving",
          "t_intrusion_stopped", "n_pstop", "n_contact", "rtf"}) {
      EXPECT_EQ(r[key], s[key]) << c << " " << key;
    }
  }
  // The two controllers really ran differently on the same person.
  EXPECT_NE(doc["runs"][0]["d_min"], doc["runs"][1]["d_min"]);
}

TEST(CompareTest, SmokeUnderReactiveAndGp) {
  const fs::path dir = testing::ScratchDir() / "cmp";
  const auto result =
      RunForesight("compare " + SmokeScenario() + " --controllers reactive,gp --out " + Quote(dir) +
                       DataFlag() + " --quiet",
                   dir.parent_path() / "compare.log");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  {
    SCOPED_TRACE("run folders");
    CheckRunFolders(dir, result);
  }
  {
    SCOPED_TRACE("compare.mp4");
    CheckSideBySideVideo(dir, result);
  }
  {
    SCOPED_TRACE("compare.md and compare.json");
    CheckTable(dir);
  }
}

// Panels wider than 4096 px together are scaled down (a short, flat scenario: cheap to render).
TEST(CompareTest, WidePanelsAreScaledWithinTheEncodersLimit) {
  const fs::path scratch = testing::ScratchDir();
  const fs::path scenario = WriteShortSmoke(scratch, "0.2", 2100, 64);
  const fs::path out = scratch / "cmp";
  const auto result = RunForesight("compare " + Quote(scenario) +
                                       " --controllers none,reactive --no-predictor --no-plots "
                                       "--quiet --out " +
                                       Quote(out) + DataFlag(),
                                   scratch / "compare.log");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const VideoProbe side = Probe(out / "compare.mp4");
  const json video = testing::LoadJson(out / "compare.json")["video"];
  EXPECT_LE(side.width, 4096);
  EXPECT_GE(side.width, 4000);
  EXPECT_EQ(side.width % 2, 0);
  EXPECT_EQ(side.height % 2, 0);
  EXPECT_EQ(side.width, 2 * video["panel_width"].get<int>());
  EXPECT_EQ(side.height, video["panel_height"].get<int>() + video["label_height"].get<int>());
  EXPECT_EQ(side.frames, Probe(out / "none" / "video.mp4").frames);
  EXPECT_EQ(side.frames, 5);
}

// ffmpeg missing: the runs and the table are written, the side-by-side video is not, the exit
// code is 1; a previous comparison's outputs (and a killed one's temporary file) are gone, and
// files that are not the comparison's are kept.
TEST(CompareTest, WithoutFfmpegWritesTheRunsAndTheTable) {
  const fs::path out = testing::ScratchDir() / "cmp";
  fs::create_directories(out);
  for (const char* stale : {"compare.mp4", "compare.md", "compare.json", "compare.mp4.tmp.4242.mp4",
                            "compare.md.tmp.4242", "notes.txt"}) {
    std::ofstream(out / stale) << "stale";
  }
  const char* path = std::getenv("PATH");
  const std::string saved = path != nullptr ? path : "";
  const fs::path scenario = WriteShortSmoke(out.parent_path(), "0.5", 320, 240);
  setenv("PATH", "/nonexistent", 1);
  const auto result = RunForesight("compare " + Quote(scenario) +
                                       " --controllers reactive,none --no-predictor --no-plots "
                                       "--quiet --out " +
                                       Quote(out) + DataFlag(),
                                   out.parent_path() / "compare.log");
  setenv("PATH", saved.c_str(), 1);
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("error: compare.mp4 not made: no video from runs reactive, none: "
                               "cannot start 'ffmpeg'"),
            std::string::npos)
      << result.output;
  EXPECT_NE(result.output.find("compare: removed the previous comparison's compare.mp4"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(out / "compare.mp4"));
  EXPECT_FALSE(fs::exists(out / "compare.mp4.tmp.4242.mp4"));
  EXPECT_FALSE(fs::exists(out / "compare.md.tmp.4242"));
  EXPECT_EQ(ReadBytes(out / "notes.txt"), "stale");
  const std::string md = ReadBytes(out / "compare.md");
  EXPECT_EQ(CountTableRows(md), 2) << md;
  EXPECT_EQ(TableRow(md, "reactive").size(), 10u);
  EXPECT_EQ(TableRow(md, "none").size(), 10u);
  EXPECT_NE(md.find("No side-by-side video: no video from runs reactive, none"), std::string::npos);
  const json doc = testing::LoadJson(out / "compare.json");
  EXPECT_EQ(doc["video"]["written"], false);
  EXPECT_EQ(doc["controllers"], json({"reactive", "none"}));
  for (const char* c : {"reactive", "none"}) {
    EXPECT_TRUE(fs::exists(out / c / "summary.json")) << c;
    EXPECT_TRUE(fs::exists(out / c / "report.html")) << c;
    EXPECT_FALSE(fs::exists(out / c / "video.mp4")) << c;
  }
}

// The folder is owned like a run folder: one another live process holds is refused.
TEST(CompareTest, RefusesAFolderInUse) {
  const fs::path out = testing::ScratchDir() / "cmp";
  fs::create_directories(out);
  std::ofstream(out / ".foresight.lock") << ::getpid() << "\n";
  const auto result = RunForesight("compare " + SmokeScenario() +
                                       " --controllers reactive,none --no-predictor --out " +
                                       Quote(out) + DataFlag(),
                                   out.parent_path() / "compare.log");
  EXPECT_EQ(result.exit_code, 2) << result.output;
  EXPECT_NE(result.output.find("folder in use by another foresight run (PID " +
                               std::to_string(::getpid())),
            std::string::npos)
      << result.output;
  EXPECT_FALSE(fs::exists(out / "reactive"));
}

// Bad input exits 2 naming the problem, before anything is written.
TEST(CompareTest, BadControllerListsAreInputErrors) {
  const fs::path scratch = testing::ScratchDir();
  const fs::path out = scratch / "never";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--controllers reactive", "--controllers 'reactive': 1 controller; compare takes 2 to 4"},
      {"--controllers none,reactive,constant_velocity,gp,oracle",
       "5 controllers; compare takes 2 to 4"},
      {"--controllers reactive,gpp",
       "unknown controller 'gpp' (one of none, reactive, constant_velocity, gp, oracle)"},
      {"--controllers gp,gp", "controller 'gp' is listed twice"},
      {"--controllers reactive,,gp", "an empty controller name"},
      {"--controllers reactive,gp --no-predictor",
       "controller mode gp acts on the GP forecast; drop --no-predictor (controller gp)"},
  };
  for (const auto& [flags, message] : cases) {
    const auto result = RunForesight(
        "compare " + SmokeScenario() + " " + flags + " --out " + Quote(out) + DataFlag(),
        scratch / "compare.log");
    EXPECT_EQ(result.exit_code, 2) << flags << "\n" << result.output;
    EXPECT_NE(result.output.find("error: "), std::string::npos) << result.output;
    EXPECT_NE(result.output.find(message), std::string::npos) << flags << "\n" << result.output;
    EXPECT_FALSE(fs::exists(out)) << flags;
  }
}

}  // namespace
}  // namespace foresight
