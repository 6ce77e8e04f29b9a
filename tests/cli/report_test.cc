// Tests the per-run outputs of issue 14 through the real executable: `foresight run` writes
// report.html (self-contained, the summary's numbers with their units, the scenario, the video
// referenced, the timeline inlined) and timeline.png (a PNG, when /usr/bin/python3 has
// matplotlib); --no-plots and a failing plot script leave the run successful;
// `foresight report` rewrites the page, marks an incomplete run, and exits 2 naming the file on a
// folder that is not a run's.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "cli_test_util.h"

namespace foresight {
namespace {

namespace fs = std::filesystem;
using testing::ReadBytes;
using testing::RunForesight;

void WriteText(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

using testing::DataFlag;
using testing::Quote;
using testing::SmokeScenario;

bool HaveMatplotlib() {
  return std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") == 0;
}

// The page's escaping (run_report.cc), to find the scenario text inside the <pre>.
std::string HtmlEscape(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&') {
      out += "&amp;";
    } else if (c == '<') {
      out += "&lt;";
    } else if (c == '>') {
      out += "&gt;";
    } else if (c == '"') {
      out += "&quot;";
    } else if (c == '\'') {
      out += "&#39;";
    } else {
      out += c;
    }
  }
  return out;
}

// The row a top-level number of summary.json becomes: name, value to four significant digits
// (integers as they are), unit.
std::string Row(const std::string& key, const nlohmann::json& value, const std::string& unit) {
  std::string number;
  if (value.is_number_integer()) {
    number = value.dump();
  } else {
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "%.4g", value.get<double>());
    number = buffer;
  }
  return "<tr><th>" + key + "</th><td class=\"num\">" + number + "</td><td class=\"unit\">" + unit +
         "</td></tr>";
}

TEST(RunReportTest, RunWritesASelfContainedReport) {
  const fs::path out = testing::ScratchDir() / "run";
  const auto run =
      RunForesight("run " + SmokeScenario() + " --out " + Quote(out) + DataFlag() + " --quiet",
                   out.parent_path() / "run.log");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("outputs in " + out.string() +
                            ": log.csv, predictions.csv, summary.json, scenario.yaml, video.mp4"),
            std::string::npos)
      << run.output;
  // predictions.csv: a header and one row per forecast update (3 s at 25 Hz).
  const std::string predictions = ReadBytes(out / "predictions.csv");
  EXPECT_EQ(std::count(predictions.begin(), predictions.end(), '\n'), 76) << predictions;
  EXPECT_NE(run.output.find("report.html\n"), std::string::npos) << run.output;
  const std::string html = ReadBytes(out / "report.html");
  ASSERT_FALSE(html.empty());
  const nlohmann::json summary = testing::LoadJson(out / "summary.json");

  for (const char* section :
       {"<!DOCTYPE html>", "<title>foresight run: smoke</title>", "<h2 id=\"timeline\">",
        "<h2 id=\"video\">", "<h2 id=\"summary\">", "<h2 id=\"prediction\">",
        "<h2 id=\"scenario\">", "<h3>Protective stops</h3>", "<h3>Reroute attempts</h3>",
        "<h3>By body part</h3>", "<video src=\"video.mp4\" controls", "data-loaded"}) {
    EXPECT_NE(html.find(section), std::string::npos) << section;
  }
  // The numbers with their units.
  EXPECT_NE(html.find(Row("d_min", summary["d_min"], "m")), std::string::npos);
  EXPECT_NE(html.find(Row("t_violation", summary["t_violation"], "s")), std::string::npos);
  EXPECT_NE(html.find(Row("violation_integral", summary["violation_integral"], "m s")),
            std::string::npos);
  EXPECT_NE(html.find(Row("n_pstop", summary["n_pstop"], "count")), std::string::npos);
  EXPECT_NE(html.find(Row("pstop_time_total", summary["pstop_time_total"], "s")),
            std::string::npos);
  EXPECT_NE(html.find(Row("slowdown", summary["slowdown"], "x (t_end / path time)")),
            std::string::npos);
  EXPECT_NE(html.find(Row("latency_ms.mean", summary["prediction"]["latency_ms"]["mean"], "ms")),
            std::string::npos);
  EXPECT_NE(html.find("<th>mpjpe [m]</th>"), std::string::npos);
  // Long column headings may wrap after every '_' (so that the wide tables fit the page).
  EXPECT_NE(html.find("<th>region_<wbr>radius_<wbr>mean [m]</th>"), std::string::npos);
  ASSERT_FALSE(summary["stops"].empty());
  EXPECT_NE(html.find(summary["stops"][0]["cause"].get<std::string>()), std::string::npos);
  // Every number of this summary has a known unit.
  EXPECT_EQ(html.find("<td class=\"unit\">?</td>"), std::string::npos);
  EXPECT_EQ(html.find(" [?]</th>"), std::string::npos);
  // The scenario as it was run, and a complete run is not marked.
  EXPECT_NE(html.find("<pre>" + HtmlEscape(ReadBytes(out / "scenario.yaml")) + "</pre>"),
            std::string::npos);
  EXPECT_EQ(html.find("INCOMPLETE"), std::string::npos);
  // Self-contained: nothing fetched from anywhere.
  for (const char* external : {"http://", "https://", "<link", "<script src", "url("}) {
    EXPECT_EQ(html.find(external), std::string::npos) << external;
  }
  if (fs::exists(out / "timeline.png")) {
    EXPECT_NE(html.find("<img class=\"timeline\" alt=\"timeline of the run (timeline.png)\" "
                        "src=\"data:image/png;base64,iVBORw0KGgo"),
              std::string::npos);
  }

  // `foresight report` writes the same page again.
  const std::string first = html;
  fs::remove(out / "report.html");
  const auto report = RunForesight("report " + Quote(out), out.parent_path() / "report.log");
  ASSERT_EQ(report.exit_code, 0) << report.output;
  EXPECT_NE(report.output.find("wrote " + (out / "report.html").string()), std::string::npos);
  EXPECT_EQ(ReadBytes(out / "report.html"), first);
}

TEST(RunReportTest, TimelineIsAPng) {
  if (!HaveMatplotlib()) GTEST_SKIP() << "/usr/bin/python3 has no matplotlib";
  const fs::path out = testing::ScratchDir() / "run";
  const auto run = RunForesight(
      "run " + SmokeScenario() + " --out " + Quote(out) + DataFlag() + " --quiet --no-video",
      out.parent_path() / "run.log");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_NE(run.output.find("scenario.yaml, timeline.png, report.html\n"), std::string::npos)
      << run.output;
  const std::string png = ReadBytes(out / "timeline.png");
  ASSERT_GT(png.size(), 24u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  const auto be32 = [&](std::size_t at) {
    return static_cast<unsigned char>(png[at]) << 24 |
           static_cast<unsigned char>(png[at + 1]) << 16 |
           static_cast<unsigned char>(png[at + 2]) << 8 | static_cast<unsigned char>(png[at + 3]);
  };
  // Four readable panels: about 1100 x 850 pixels, tens of kB (not an empty figure).
  EXPECT_GE(be32(16), 800);
  EXPECT_GE(be32(20), 600);
  EXPECT_GT(png.size(), 30000u);
  EXPECT_LT(png.size(), 1000000u);
  for (const auto& entry : fs::directory_iterator(out)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos)
        << entry.path();  // the atomic write left no temporary file
  }
}

TEST(RunReportTest, NoPlotsWritesNoTimelineAndRemovesTheOldOne) {
  const fs::path out = testing::ScratchDir() / "run";
  fs::create_directories(out);
  WriteText(out / "timeline.png", "stale");
  const auto run = RunForesight("run " + SmokeScenario() + " --out " + Quote(out) + DataFlag() +
                                    " --quiet --no-video --controller reactive --no-predictor "
                                    "--no-plots",
                                out.parent_path() / "run.log");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  EXPECT_FALSE(fs::exists(out / "timeline.png"));
  EXPECT_FALSE(fs::exists(out / "predictions.csv"));  // no forecaster, no forecast to log
  EXPECT_NE(run.output.find("removed the previous run's timeline.png (not written by this run)"),
            std::string::npos)
      << run.output;
  EXPECT_NE(run.output.find("outputs in " + out.string() +
                            ": log.csv, summary.json, scenario.yaml, report.html\n"),
            std::string::npos)
      << run.output;
  const std::string html = ReadBytes(out / "report.html");
  EXPECT_NE(html.find("no timeline.png in this folder"), std::string::npos);
  EXPECT_NE(html.find("no video.mp4 in this folder"), std::string::npos);
  EXPECT_EQ(html.find("<video"), std::string::npos);
}

// scripts/ in the current directory comes first (plot_script.h): a failing plot script there.
TEST(RunReportTest, AFailingPlotScriptDoesNotFailTheRun) {
  if (!HaveMatplotlib()) GTEST_SKIP() << "/usr/bin/python3 has no matplotlib";
  const fs::path dir = testing::ScratchDir();
  fs::create_directories(dir / "scripts");
  WriteText(dir / "scripts/plot_timeline.py",
            "import sys\nprint('plotting')\nsys.exit('error: something broke')\n");
  const fs::path out = dir / "run";
  const std::string command = "cd " + Quote(dir) + " && " +
                              Quote(testing::BinaryDir() / "foresight") + " run " +
                              SmokeScenario() + " --out " + Quote(out) + DataFlag() +
                              " --quiet --no-video --controller reactive --no-predictor >" +
                              Quote(dir / "run.log") + " 2>&1";
  const int status = std::system(command.c_str());
  const std::string log = ReadBytes(dir / "run.log");
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 0) << log;
  EXPECT_NE(log.find("timeline.png failed: plot_timeline.py failed (exit code 1): error: "
                     "something broke\n"),
            std::string::npos)
      << log;
  EXPECT_EQ(log.find("plotting"), std::string::npos) << log;  // the script's output is kept out
  EXPECT_NE(log.find("scenario.yaml, report.html\n"), std::string::npos) << log;
  EXPECT_TRUE(fs::exists(out / "report.html"));
}

TEST(RunReportTest, IncompleteRunIsMarked) {
  const fs::path dir = testing::ScratchDir();
  WriteText(dir / "summary.json",
            R"({"complete": false, "error": "interrupted", "t_end": 1.25, "d_min": 0.5})");
  const auto report = RunForesight("report " + Quote(dir), dir / "report.log");
  ASSERT_EQ(report.exit_code, 0) << report.output;
  const std::string html = ReadBytes(dir / "report.html");
  EXPECT_NE(html.find("<div class=\"incomplete\" id=\"incomplete\">INCOMPLETE RUN: summary.json "
                      "says \"complete\": false (interrupted)"),
            std::string::npos);
  EXPECT_NE(html.find("up to 1.25 s"), std::string::npos);
  EXPECT_NE(html.find(Row("d_min", 0.5, "m")), std::string::npos);
  EXPECT_NE(html.find("no scenario.yaml in this folder"), std::string::npos);
}

TEST(RunReportTest, BadFoldersExitWithCode2NamingTheFile) {
  const fs::path dir = testing::ScratchDir();
  const fs::path missing = dir / "no_such_run";
  auto r = RunForesight("report " + Quote(missing), dir / "missing.log");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("error: " + missing.string() + ": no such folder"), std::string::npos)
      << r.output;

  fs::create_directories(dir / "empty");
  r = RunForesight("report " + Quote(dir / "empty"), dir / "empty.log");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("error: " + (dir / "empty/summary.json").string() +
                          ": missing: not the folder of a foresight run"),
            std::string::npos)
      << r.output;

  fs::create_directories(dir / "malformed");
  WriteText(dir / "malformed/summary.json", "{\"complete\": tru");
  r = RunForesight("report " + Quote(dir / "malformed"), dir / "malformed.log");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(
      r.output.find("error: " + (dir / "malformed/summary.json").string() + ": malformed JSON: "),
      std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "malformed/report.html"));

  fs::create_directories(dir / "array");
  WriteText(dir / "array/summary.json", "[1, 2]");
  r = RunForesight("report " + Quote(dir / "array"), dir / "array.log");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find((dir / "array/summary.json").string() + ": not a run summary"),
            std::string::npos)
      << r.output;
}

}  // namespace
}  // namespace foresight
