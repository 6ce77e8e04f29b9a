// WriteSweepReport (sweep_report.h).
#include "sweep_report.h"

#include <algorithm>
#include <sstream>
#include <string>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "run_report.h"

namespace foresight::cli {
namespace {

namespace fs = std::filesystem;

std::string Required(const fs::path& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw InputError(path, 0, "missing: not the folder of a foresight sweep");
  }
  return ReadFile(path);
}

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string field;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        field += '"';
        ++i;
      } else if (c == '"') {
        quoted = false;
      } else {
        field += c;
      }
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(field);
      field.clear();
    } else {
      field += c;
    }
  }
  out.push_back(field);
  return out;
}

// Inline markdown of sweep.md: `code` and nothing else.
std::string Inline(const std::string& text) {
  std::string out;
  bool code = false;
  for (char c : text) {
    if (c == '`') {
      out += code ? "</code>" : "<code>";
      code = !code;
    } else {
      out += HtmlEscape(std::string(1, c));
    }
  }
  if (code) out += "</code>";
  return out;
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
        row += (header_row ? "<th>" : "<td>") + Inline(text) + (header_row ? "</th>" : "</td>");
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

fs::path WriteSweepReport(const fs::path& dir) {
  const std::string md = Required(dir / "sweep.md");
  const std::string csv = Required(dir / "sweep.csv");
  std::string html = HtmlPageStart("foresight sweep: " + dir.filename().string());
  html += MarkdownToHtml(md);
  html += "<h2 id=\"plot\">Safety against productivity</h2>\n";
  std::error_code ec;
  if (fs::is_regular_file(dir / "sweep.png", ec)) {
    html +=
        "<img class=\"timeline\" alt=\"safety against productivity per controller (sweep.png)\" "
        "src=\"data:image/png;base64," +
        Base64(ReadFile(dir / "sweep.png")) + "\">\n";
  } else {
    html += "<p class=\"note\">no sweep.png (written when /usr/bin/python3 has matplotlib)</p>\n";
  }
  // One row per run, its report one click away.
  std::istringstream rows(csv);
  std::string line;
  std::getline(rows, line);
  const std::vector<std::string> header = SplitCsvLine(line);
  auto column = [&](const std::string& name) {
    for (std::size_t i = 0; i < header.size(); ++i) {
      if (header[i] == name) return static_cast<int>(i);
    }
    return -1;
  };
  const std::vector<std::string> shown = {"cycles",    "slowdown",           "d_min",
                                          "t_unsafe",  "t_violation_moving", "n_pstop",
                                          "n_contact", "n_contact_critical"};
  html +=
      "<h2 id=\"runs\">Runs</h2>\n<div class=\"scroll\"><table>\n<tr><th>scenario</th>"
      "<th>controller</th><th>seed</th><th>state</th>";
  for (const std::string& c : shown) html += "<th>" + HtmlEscape(c) + "</th>";
  html += "<th>report</th></tr>\n";
  const int scenario = column("scenario"), controller = column("controller"), seed = column("seed"),
            state = column("state");
  if (scenario < 0 || controller < 0 || seed < 0 || state < 0) {
    throw InputError(dir / "sweep.csv", 1, "not a sweep table (no scenario/controller/seed)");
  }
  long line_number = 1;
  while (std::getline(rows, line)) {
    ++line_number;
    const std::vector<std::string> f = SplitCsvLine(line);
    if (static_cast<int>(f.size()) <= std::max({scenario, controller, seed, state})) {
      throw InputError(dir / "sweep.csv", line_number, "too few fields");
    }
    const std::string run =
        "runs/" + f[scenario] + "/" + f[controller] + "/seed" + f[seed] + "/report.html";
    html += "<tr><td>" + HtmlEscape(f[scenario]) + "</td><td>" + HtmlEscape(f[controller]) +
            "</td><td class=\"num\">" + HtmlEscape(f[seed]) + "</td><td>" + HtmlEscape(f[state]) +
            "</td>";
    for (const std::string& c : shown) {
      const int i = column(c);
      html += "<td class=\"num\">" +
              (i >= 0 && i < static_cast<int>(f.size()) ? HtmlEscape(f[i]) : std::string()) +
              "</td>";
    }
    html += fs::is_regular_file(dir / run, ec)
                ? "<td><a href=\"" + HtmlEscape(run) + "\">report</a></td></tr>\n"
                : "<td class=\"null\">-</td></tr>\n";
  }
  html += "</table></div>\n";
  html += HtmlPageEnd();
  const fs::path out = dir / "sweep.html";
  WriteFileAtomically(out, html);
  return out;
}

}  // namespace foresight::cli
