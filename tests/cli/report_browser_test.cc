// report.html as a person sees it (issue 14): headless Chromium (Debian's `chromium`) opens the
// report of a smoke run, the page's own check (run_report.h) must say every image and the video's
// first frame decoded and no wide table is wider than the 1200 px window (data-wide), the console
// must stay empty, and the screenshot is kept in
// build/test_artifacts/report_browser/ beside the run it shows. A copy with a corrupt image must
// fail the same check (so the check can fail). Skipped without chromium.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "cli_test_util.h"

namespace foresight {
namespace {

namespace fs = std::filesystem;
using testing::ReadBytes;
using testing::RunForesight;

using testing::Quote;

std::string FindChromium() {
  for (const char* candidate : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (fs::exists(candidate)) return candidate;
  }
  return "";
}

struct PageResult {
  int exit_code = -1;
  std::string dom;
  std::string log;  ///< chromium's stderr
};

// Virtual time lets the page finish loading (the video's metadata) without a fixed sleep;
// --enable-logging=stderr prints every console message as "...:CONSOLE..." lines.
PageResult OpenPage(const std::string& chromium, const fs::path& page, const fs::path& work,
                    const std::string& extra) {
  const std::string flags =
      "--headless --no-sandbox --disable-gpu --hide-scrollbars --enable-logging=stderr --v=0 "
      "--virtual-time-budget=10000 --window-size=1200,2000 ";
  const fs::path dom = work / (page.stem().string() + ".dom.html");
  const fs::path log = work / (page.stem().string() + ".chromium.log");
  const std::string command = "timeout 120 " + Quote(chromium) + " " + flags + extra + " " +
                              Quote("file://" + page.string()) + " >" + Quote(dom) + " 2>" +
                              Quote(log);
  const int status = std::system(command.c_str());
  PageResult result;
  if (status != -1 && WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  result.dom = ReadBytes(dom);
  result.log = ReadBytes(log);
  return result;
}

std::string ConsoleLines(const std::string& log) {
  std::istringstream in(log);
  std::string line, console;
  while (std::getline(in, line)) {
    if (line.find(":CONSOLE") != std::string::npos) console += line + "\n";
  }
  return console;
}

std::string BodyTag(const std::string& dom) {
  std::smatch m;
  return std::regex_search(dom, m, std::regex("<body[^>]*>")) ? m.str() : "";
}

TEST(ReportBrowserTest, ReportLoadsWithoutErrorsInChromium) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (apt-get install chromium)";
  const fs::path artifacts = testing::BinaryDir() / "test_artifacts/report_browser";
  fs::remove_all(artifacts);
  fs::create_directories(artifacts);
  const fs::path out = artifacts / "run";
  const auto run =
      RunForesight("run " + Quote(testing::SourceDir() / "scenarios/smoke.yaml") + " --out " +
                       Quote(out) + " --data " + Quote(testing::DataRoot()) + " --quiet",
                   artifacts / "run.log");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  ASSERT_TRUE(fs::exists(out / "report.html"));
  ASSERT_TRUE(fs::exists(out / "video.mp4"));
  const bool has_timeline = fs::exists(out / "timeline.png");

  const PageResult page = OpenPage(chromium, out / "report.html", artifacts, "--dump-dom");
  ASSERT_EQ(page.exit_code, 0) << page.log;
  const std::string body = BodyTag(page.dom);
  EXPECT_NE(body.find("data-loaded=\"ok\""), std::string::npos) << body;
  EXPECT_NE(body.find(has_timeline ? "data-images=\"1/1\"" : "data-images=\"0/0\""),
            std::string::npos)
      << body;
  EXPECT_NE(body.find("data-video=\"320x240\""), std::string::npos) << body;  // smoke.yaml's size
  // Every wide table (the stops, the reroutes, the horizons) fits a 1200 px window.
  EXPECT_NE(body.find("data-wide=\"0\""), std::string::npos) << body;
  EXPECT_EQ(ConsoleLines(page.log), "");

  const fs::path screenshot = artifacts / "report_screenshot.png";
  const PageResult shot =
      OpenPage(chromium, out / "report.html", artifacts, "--screenshot=" + Quote(screenshot));
  ASSERT_EQ(shot.exit_code, 0) << shot.log;
  EXPECT_EQ(ConsoleLines(shot.log), "");
  const std::string png = ReadBytes(screenshot);
  ASSERT_GT(png.size(), 24u) << screenshot;
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_GT(png.size(), 50000u) << "a blank page?";
  std::printf("screenshot: %s\n", screenshot.string().c_str());

  // The check fails on a page whose image does not decode.
  if (has_timeline) {
    std::string broken = ReadBytes(out / "report.html");
    const std::string marker = "base64,iVBORw0KGgo";
    const auto at = broken.find(marker);
    ASSERT_NE(at, std::string::npos);
    broken.replace(at + 7, 11, "AAAAAAAAAAA");
    const fs::path broken_page = out / "broken_report.html";
    std::ofstream(broken_page, std::ios::binary) << broken;
    const PageResult bad = OpenPage(chromium, broken_page, artifacts, "--dump-dom");
    EXPECT_NE(BodyTag(bad.dom).find("data-loaded=\"error\""), std::string::npos)
        << BodyTag(bad.dom);
    EXPECT_NE(BodyTag(bad.dom).find("data-images=\"0/1\""), std::string::npos);
  }
}

TEST(ReportBrowserTest, SweepPageLoadsWithoutErrorsInChromium) {
  const std::string chromium = FindChromium();
  if (chromium.empty()) GTEST_SKIP() << "chromium is not installed (apt-get install chromium)";
  const fs::path artifacts = testing::BinaryDir() / "test_artifacts/sweep_browser";
  fs::remove_all(artifacts);
  fs::create_directories(artifacts);
  const fs::path out = artifacts / "sweep";
  const auto sweep = RunForesight("sweep " + testing::SmokeScenario() +
                                      " --controllers none,reactive --no-predictor --quiet" +
                                      testing::DataFlag() + " --out " + Quote(out),
                                  artifacts / "sweep.log");
  ASSERT_EQ(sweep.exit_code, 0) << sweep.output;
  ASSERT_TRUE(fs::exists(out / "sweep.html"));
  const bool has_plot = fs::exists(out / "sweep.png");
  const std::string html = ReadBytes(out / "sweep.html");
  // One row per run, linking to the run's own report; no network.
  EXPECT_NE(html.find("href=\"runs/smoke/none/seed1/report.html\""), std::string::npos);
  EXPECT_NE(html.find("href=\"runs/smoke/reactive/seed1/report.html\""), std::string::npos);
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  // No gp in this sweep: the page says so instead of "Nowhere." (gp did worse nowhere).
  EXPECT_NE(html.find("<code>gp</code> is not among the sweep&#39;s controllers (none, reactive): "
                      "nothing to compare."),
            std::string::npos);
  EXPECT_EQ(html.find("Nowhere"), std::string::npos);
  EXPECT_NE(ReadBytes(out / "sweep.md")
                .find("`gp` is not among the sweep's controllers (none, reactive): nothing to "
                      "compare."),
            std::string::npos);

  const PageResult page = OpenPage(chromium, out / "sweep.html", artifacts, "--dump-dom");
  ASSERT_EQ(page.exit_code, 0) << page.log;
  const std::string body = BodyTag(page.dom);
  EXPECT_NE(body.find("data-loaded=\"ok\""), std::string::npos) << body;
  EXPECT_NE(body.find(has_plot ? "data-images=\"1/1\"" : "data-images=\"0/0\""), std::string::npos)
      << body;
  // The per-controller table and the runs table fit a 1200 px window (no sideways scrolling).
  EXPECT_NE(body.find("data-wide=\"0\""), std::string::npos) << body;
  EXPECT_EQ(ConsoleLines(page.log), "");
  const fs::path screenshot = artifacts / "sweep_screenshot.png";
  const PageResult shot =
      OpenPage(chromium, out / "sweep.html", artifacts, "--screenshot=" + Quote(screenshot));
  ASSERT_EQ(shot.exit_code, 0) << shot.log;
  EXPECT_EQ(ReadBytes(screenshot).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  std::printf("screenshot: %s\n", screenshot.string().c_str());
}

}  // namespace
}  // namespace foresight
