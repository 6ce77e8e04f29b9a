// WriteSweepReport (sweep_report.h).
#include "sweep_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <regex>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/sim/run_report.h"

namespace foresight::cli {
namespace {

namespace fs = std::filesystem;

// Inline markdown of sweep.md: `code` and nothing else. A heading may wrap after every '_'.
std::string Inline(const std::string& text, bool heading = false) {
  std::string out;
  bool code = false;
  for (char c : text) {
    if (c == '`') {
      out += code ? "</code>" : "<code>";
      code = !code;
    } else {
      out += heading ? sim::HtmlHeading(std::string(1, c)) : sim::HtmlEscape(std::string(1, c));
    }
  }
  if (code) out += "</code>";
  return out;
}

// A body cell of a sweep.md table: a mean with its interval ("0.31 [0.28, 0.35]") as the mean
// over the interval (so that the per-controller table fits the page), a number or a count of
// runs ("2/3") right-aligned, anything else as text.
std::string BodyCell(const std::string& text) {
  static const std::regex kInterval(R"((-?[0-9.]+) (\[-?[0-9.]+, -?[0-9.]+\]))");
  static const std::regex kNumber(R"(-?[0-9.]+|[0-9]+/[0-9]+)");
  std::smatch m;
  if (std::regex_match(text, m, kInterval)) {
    return "<td class=\"num\">" + m.str(1) + "<br><span class=\"ci\">" + m.str(2) + "</span></td>";
  }
  if (std::regex_match(text, kNumber)) return "<td class=\"num\">" + text + "</td>";
  return "<td>" + Inline(text) + "</td>";
}

// sweep.md as HTML: headings, bullet lines, paragraphs and pipe tables (its whole syntax).
std::string MarkdownToHtml(const std::string& md) {
  std::istringstream in(md);
  std::string line, html;
  bool in_table = false, in_list = false, header_row = false;
  auto close = [&] {
    if (in_table) html += "</table></div>\n";
    if (in_list) html += "</ul>\n";
    in_table = in_list = false;
  };
  while (std::getline(in, line)) {
    if (line.rfind("|", 0) == 0) {
      if (line.find("---") != std::string::npos &&
          line.find_first_not_of("|- ") == std::string::npos)
        continue;  // the header separator
      if (!in_table) {
        close();
        html += "<div class=\"scroll\"><table>\n";
        in_table = header_row = true;
      }
      std::string row = "<tr>";
      std::stringstream cells(line.substr(1));
      std::string cell;
      while (std::getline(cells, cell, '|')) {
        const auto a = cell.find_first_not_of(' '), b = cell.find_last_not_of(' ');
        const std::string text = a == std::string::npos ? "" : cell.substr(a, b - a + 1);
        row += header_row ? "<th>" + Inline(text, true) + "</th>" : BodyCell(text);
      }
      html += row + "</tr>\n";
      header_row = false;
      continue;
    }
    if (in_table) close();
    if (line.rfind("# ", 0) == 0) {
      close();
      html += "<h1>" + Inline(line.substr(2)) + "</h1>\n";
    } else if (line.rfind("## ", 0) == 0) {
      close();
      html += "<h2>" + Inline(line.substr(3)) + "</h2>\n";
    } else if (line.rfind("- ", 0) == 0) {
      if (!in_list) html += "<ul>\n";
      in_list = true;
      html += "<li>" + Inline(line.substr(2)) + "</li>\n";
    } else if (!line.empty()) {
      close();
      html += "<p>" + Inline(line) + "</p>\n";
    } else {
      close();
    }
  }
  close();
  return html;
}

}  // namespace

fs::path WriteSweepReport(const fs::path& dir, const sim::SweepTables& tables) {
  std::string html = sim::HtmlPageStart("foresight sweep: " + dir.filename().string());
  html += MarkdownToHtml(tables.markdown);
  html += "<h2 id=\"plot\">Safety against productivity</h2>\n";
  std::error_code ec;
  if (fs::is_regular_file(dir / "sweep.png", ec)) {
    html +=
        "<img class=\"timeline\" alt=\"safety against productivity per controller (sweep.png)\" "
        "src=\"data:image/png;base64," +
        sim::Base64(ReadFile(dir / "sweep.png")) + "\">\n";
  } else {
    html += "<p class=\"note\">no sweep.png (written when /usr/bin/python3 has matplotlib)</p>\n";
  }
  // One row per run, its report one click away.
  const std::vector<std::string> shown = {"cycles",    "slowdown",           "d_min",
                                          "t_unsafe",  "t_violation_moving", "n_pstop",
                                          "n_contact", "n_contact_critical"};
  const std::span<const std::string> columns = sim::SweepColumns();
  std::vector<std::size_t> index;
  for (const std::string& c : shown)
    index.push_back(std::find(columns.begin(), columns.end(), c) - columns.begin());
  html +=
      "<h2 id=\"runs\">Runs</h2>\n<div class=\"scroll\"><table>\n<tr><th>scenario</th>"
      "<th>controller</th><th>seed</th><th>state</th>";
  for (const std::string& c : shown) html += "<th>" + sim::HtmlHeading(c) + "</th>";
  html += "<th>report</th></tr>\n";
  for (const sim::SweepRow& r : tables.rows) {
    const std::string link =
        (sim::SweepRunFolder(r.job.scenario, r.job.controller, r.job.seed) / "report.html")
            .generic_string();
    html += "<tr><td>" + sim::HtmlEscape(r.job.scenario) + "</td><td>" +
            sim::HtmlEscape(r.job.controller) + "</td><td class=\"num\">" +
            std::to_string(r.job.seed) + "</td><td>" + sim::RunFolderStateToString(r.state) +
            "</td>";
    for (std::size_t i : index) {
      char text[64] = "";
      if (i < r.values.size() && std::isfinite(r.values[i]))
        std::snprintf(text, sizeof(text), "%.6g", r.values[i]);
      html += std::string("<td class=\"num\">") + text + "</td>";
    }
    html += fs::is_regular_file(dir / link, ec)
                ? "<td><a href=\"" + sim::HtmlEscape(link) + "\">report</a></td></tr>\n"
                : "<td class=\"null\">-</td></tr>\n";
  }
  html += "</table></div>\n";
  html += sim::HtmlPageEnd();
  const fs::path out = dir / "sweep.html";
  WriteFileAtomically(out, html);
  return out;
}

}  // namespace foresight::cli
