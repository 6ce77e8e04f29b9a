// WriteRunReport and the derived outputs of a run (run_report.h).
#include "foresight/sim/run_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/sim/plot_script.h"

namespace foresight::sim {

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string EscapeText(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&#39;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

/// A column heading: escaped, and free to wrap after every '_' (<wbr>), so that a table of long
/// snake_case keys (the stops, the per-controller means) fits the page instead of overflowing it.
std::string HeadingText(std::string_view s) {
  std::string out;
  for (char c : s) out += c == '_' ? std::string("_<wbr>") : EscapeText(std::string_view(&c, 1));
  return out;
}

std::string EncodeBase64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16 |
                       static_cast<unsigned char>(bytes[i + 1]) << 8 |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += kAlphabet[v >> 6 & 63];
    out += kAlphabet[v & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += i + 1 < bytes.size() ? kAlphabet[v >> 6 & 63] : '=';
    out += '=';
  }
  return out;
}

/// Four significant digits: enough to read a metric, and what the tests look for.
std::string FormatNumber(const json& v) {
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  const double x = v.get<double>();
  if (!std::isfinite(x)) return std::isnan(x) ? "nan" : (x > 0 ? "inf" : "-inf");
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.4g", x);
  return buffer;
}

bool IsNumeric(const json& v) {
  if (v.is_number()) return true;
  if (!v.is_array() || v.empty()) return false;
  for (const json& x : v) {
    if (!x.is_number()) return false;
  }
  return true;
}

std::string FormatValue(const json& v) {
  if (v.is_null()) return "<span class=\"null\">null</span>";
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_string()) return EscapeText(v.get<std::string>());
  if (v.is_number()) return FormatNumber(v);
  if (v.is_array() && v.empty()) return "<span class=\"null\">none</span>";
  if (IsNumeric(v)) {
    std::string s;
    for (const json& x : v) s += (s.empty() ? "" : ", ") + FormatNumber(x);
    return s;
  }
  return "<code>" + EscapeText(v.dump()) + "</code>";
}

/// A table cell; numbers right-aligned so that a column of them reads by magnitude.
std::string Cell(const json& v) {
  return std::string(IsNumeric(v) ? "<td class=\"num\">" : "<td>") + FormatValue(v) + "</td>";
}

// The units of summary.json's numbers (run.h, safety_metrics.h, prediction.h). A number whose
// key is not here shows "?" as its unit, which the report test catches.
std::string UnitOf(std::string_view parent, std::string_view key) {
  static const std::map<std::string_view, std::string_view> kByParent = {
      {"latency_ms", "ms"},
      {"d_min_by_part", "m"},
      {"pstop_time_by_cause", "s"},
      {"n_pstop_by_cause", "stops"},
      {"contact_energy_ratio_by_part", "E / E_max"}};
  static const std::map<std::string_view, std::string_view> kByKey = {
      {"d_min", "m"},
      {"d_p05", "m"},
      {"max_violation_depth", "m"},
      {"hindsight_margin_min", "m"},
      {"separation", "m"},
      {"protective_separation", "m"},
      {"braking_distance", "m"},
      {"mpjpe", "m"},
      {"region_radius_mean", "m"},
      {"via_W", "m (world x, y, z)"},
      {"t", "s"},
      {"t_dmin", "s"},
      {"t_violation", "s"},
      {"t_violation_moving", "s"},
      {"t_intrusion_stopped", "s"},
      {"t_unsafe", "s"},
      {"t_task", "s"},
      {"t_task_nominal", "s"},
      {"t_end", "s"},
      {"t_trigger", "s"},
      {"t_resume", "s"},
      {"t_standstill", "s"},
      {"t_finish", "s"},
      {"t_finish_wait", "s"},
      {"pstop_time_total", "s"},
      {"pstop_time_mean", "s"},
      {"pstop_time_max", "s"},
      {"path_time", "s"},
      {"run_wall_time", "s"},
      {"cycle_times", "s"},
      {"update_period", "s"},
      {"violation_integral", "m s"},
      {"robot_speed", "m/s"},
      {"alpha", "1 (speed scale)"},
      {"alpha_mean", "1 (speed scale)"},
      {"time_scaled_fraction", "fraction of the run"},
      {"coverage", "fraction of joints"},
      {"contact_energy_ratio_max", "E / E_max"},
      {"slowdown", "x (t_end / path time)"},
      {"rtf", "x real time"},
      {"kappa", "sigma"},
      {"n_interventions", "steps"},
      {"step", "forecast steps (0.04 s)"},
      {"num_updates", "updates"},
      {"samples", "samples"},
      {"frames", "frames"},
      {"task_cycles", "cycles"},
      {"cycles_nominal", "cycles"},
      {"mujoco_warnings", "warnings"},
      {"success", ""}};  // true, false or null (not judged): no number
  if (auto it = kByParent.find(parent); it != kByParent.end()) return std::string(it->second);
  if (auto it = kByKey.find(key); it != kByKey.end()) return std::string(it->second);
  if (key.substr(0, 2) == "n_") return "count";
  return "?";
}

std::string UnitCell(std::string_view parent, std::string_view key, const json& v) {
  // null stands for a number that does not exist (never reached, not judged): it has a unit too.
  const bool number_like = IsNumeric(v) || v.is_null();
  return "<td class=\"unit\">" + (number_like ? EscapeText(UnitOf(parent, key)) : std::string()) +
         "</td>";
}

/// One table row per key; nested objects become rows "parent.key".
void AppendRows(std::string* html, const json& object, const std::string& prefix,
                std::string_view parent) {
  for (const auto& [key, value] : object.items()) {
    if (value.is_object()) {
      AppendRows(html, value, prefix + key + ".", key);
      continue;
    }
    *html += "<tr><th>" + EscapeText(prefix + key) + "</th>" + Cell(value) +
             UnitCell(parent, key, value) + "</tr>\n";
  }
}

std::string KeyValueTable(const json& object, std::string_view parent = "") {
  std::string html = "<table class=\"kv\"><tr><th>quantity</th><th>value</th><th>unit</th></tr>\n";
  AppendRows(&html, object, "", parent);
  return html + "</table>\n";
}

/// Arrays of objects (stops, reroute attempts): one row per element, one column per key.
std::string ListTable(const json& list) {
  if (!list.is_array() || list.empty()) return "<p class=\"note\">none</p>\n";
  std::vector<std::string> keys;
  for (const json& row : list) {
    if (!row.is_object()) continue;
    for (const auto& [key, value] : row.items()) {
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) keys.push_back(key);
    }
  }
  std::string html = "<div class=\"scroll\"><table class=\"list\"><tr><th>#</th>";
  for (const std::string& key : keys) {
    std::string unit;
    for (const json& row : list) {
      if (row.is_object() && row.contains(key) && IsNumeric(row[key])) unit = UnitOf("", key);
    }
    html +=
        "<th>" + HeadingText(key) + (unit.empty() ? "" : " [" + EscapeText(unit) + "]") + "</th>";
  }
  html += "</tr>\n";
  int n = 0;
  for (const json& row : list) {
    html += "<tr><td>" + std::to_string(++n) + "</td>";
    for (const std::string& key : keys) {
      html += row.is_object() && row.contains(key) ? Cell(row[key]) : std::string("<td></td>");
    }
    html += "</tr>\n";
  }
  return html + "</table></div>\n";
}

/// Rows of the same keys of several objects side by side (per cause, per body part).
std::string JoinedTable(const std::string& first_column,
                        const std::vector<std::pair<std::string, const json*>>& columns) {
  std::vector<std::string> rows;
  for (const auto& [name, object] : columns) {
    if (object == nullptr || !object->is_object()) continue;
    for (const auto& [key, value] : object->items()) {
      if (std::find(rows.begin(), rows.end(), key) == rows.end()) rows.push_back(key);
    }
  }
  std::string html = "<table class=\"list\"><tr><th>" + EscapeText(first_column) + "</th>";
  for (const auto& [name, object] : columns) {
    if (object == nullptr || !object->is_object()) continue;
    html += "<th>" + EscapeText(name) + " [" + EscapeText(UnitOf(name, "")) + "]</th>";
  }
  html += "</tr>\n";
  for (const std::string& row : rows) {
    html += "<tr><th>" + EscapeText(row) + "</th>";
    for (const auto& [name, object] : columns) {
      if (object == nullptr || !object->is_object()) continue;
      html += object->contains(row) ? Cell((*object)[row]) : std::string("<td></td>");
    }
    html += "</tr>\n";
  }
  return html + "</table>\n";
}

/// The top-level keys of summary.json in groups; keys of no group land in "Other".
struct Group {
  const char* title;
  std::vector<const char*> keys;
};

const std::vector<Group>& Groups() {
  static const std::vector<Group> kGroups = {
      {"Run",
       {"complete", "error", "t_end", "controller_mode", "forecaster", "run_wall_time", "rtf",
        "mujoco_version", "mujoco_warnings"}},
      {"Separation and ISO/TS 15066 violations (d &lt; S_p)",
       {"d_min", "t_dmin", "d_p05", "n_violation", "t_violation", "t_violation_moving",
        "t_intrusion_stopped", "max_violation_depth", "violation_integral"}},
      {"Hindsight safety (a stop commanded now reaches where the person really is)",
       {"t_unsafe", "n_unsafe", "hindsight_margin_min"}},
      {"Speed scaling, protective stops, reroutes",
       {"alpha_mean", "time_scaled_fraction", "n_interventions", "n_pstop", "pstop_time_total",
        "pstop_time_mean", "pstop_time_max", "n_reroute_attempted", "n_reroute_accepted"}},
      {"Contacts and collisions",
       {"n_contact", "n_contact_critical", "n_contact_robot_stopped", "contact_energy_ratio_max",
        "n_collision_static", "n_collision_self"}},
      {"Task",
       {"task_cycles", "cycles_nominal", "cycle_times", "t_task", "t_task_nominal", "success",
        "path_time", "slowdown"}},
  };
  return kGroups;
}

/// The group's keys present in summary, in the group's order (a json object would sort them).
std::string GroupTable(const json& summary, const Group& group, std::set<std::string>* used) {
  std::string rows;
  for (const char* key : group.keys) {
    used->insert(key);
    if (!summary.contains(key)) continue;
    const json& value = summary[key];
    rows +=
        "<tr><th>" + EscapeText(key) + "</th>" + Cell(value) + UnitCell("", key, value) + "</tr>\n";
  }
  if (rows.empty()) return "";
  return "<div><h3>" + std::string(group.title) +
         "</h3>\n<table class=\"kv\"><tr><th>quantity</th><th>value</th><th>unit</th></tr>\n" +
         rows + "</table></div>\n";
}

/// The scenario's name: its top-level `name:` (the folder's name if there is none).
std::string ScenarioName(const std::string& yaml, const fs::path& dir) {
  std::string::size_type at = 0;
  while (at < yaml.size()) {
    const std::string::size_type end = yaml.find('\n', at);
    std::string line = yaml.substr(at, end == std::string::npos ? std::string::npos : end - at);
    if (line.rfind("name:", 0) == 0) {
      std::string name = line.substr(5);
      const auto first = name.find_first_not_of(" \t\"'");
      const auto last = name.find_last_not_of(" \t\"'\r");
      if (first != std::string::npos) return name.substr(first, last + 1 - first);
    }
    if (end == std::string::npos) break;
    at = end + 1;
  }
  return fs::absolute(dir).lexically_normal().filename().string();
}

constexpr const char* kStyle = R"(<style>
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1150px; color: #212121; }
h1 { margin-bottom: 0.2em; }
h2 { border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.6em; }
.sub { color: #555; margin-top: 0; }
.incomplete { background: #ffebee; border: 2px solid #c62828; color: #b71c1c; padding: 0.8em;
  font-weight: bold; }
.complete { color: #2e7d32; }
table { border-collapse: collapse; margin: 0.5em 0; font-size: 0.9em; }
th, td { border: 1px solid #ddd; padding: 0.25em 0.6em; text-align: left; }
tr:first-child th { background: #f5f5f5; }
td.num { font-family: monospace; text-align: right; }
.scroll { overflow-x: auto; }
.scroll table { font-size: 0.8em; }
.scroll th, .scroll td { padding: 0.2em 0.45em; }
.ci { color: #666; white-space: nowrap; }
td.unit { color: #555; }
.null { color: #999; }
.note { color: #666; font-style: italic; }
.grid { display: flex; flex-wrap: wrap; gap: 0 2em; align-items: flex-start; }
.grid > div { flex: 1 1 480px; }
img.timeline { width: 100%; border: 1px solid #ddd; }
video { max-width: 100%; }
pre { background: #f7f7f7; border: 1px solid #ddd; padding: 0.6em; font-size: 0.85em;
  overflow-x: auto; }
</style>
)";

// For the browser test (run_report.h): every image decoded and the video's first frame
// (loadeddata: decoded, not only its header read).
constexpr const char* kLoadCheckScript = R"(<script>
(function () {
  var failed = false, pending = 1;
  window.addEventListener("error", function () { failed = true; }, true);
  function settle(ok) {
    if (!ok) failed = true;
    if (--pending === 0) document.body.setAttribute("data-loaded", failed ? "error" : "ok");
  }
  window.addEventListener("load", function () {
    var images = document.images, decoded = 0;
    for (var i = 0; i < images.length; i++) {
      if (images[i].complete && images[i].naturalWidth > 0) decoded++;
    }
    document.body.setAttribute("data-images", decoded + "/" + images.length);
    var wide = 0, boxes = document.querySelectorAll(".scroll");
    for (var j = 0; j < boxes.length; j++) {
      if (boxes[j].scrollWidth > boxes[j].clientWidth) wide++;
    }
    document.body.setAttribute("data-wide", String(wide));
    if (decoded !== images.length) failed = true;
    var video = document.querySelector("video");
    function noteVideo() {
      document.body.setAttribute("data-video", video.videoWidth + "x" + video.videoHeight);
    }
    if (video && video.readyState >= 2) noteVideo();
    if (video && video.readyState < 2) {
      pending++;
      video.addEventListener("loadeddata", function () { noteVideo(); settle(true); });
      video.addEventListener("error", function () { settle(false); });
    }
    settle(true);
  });
})();
</script>
)";

}  // namespace

std::string HtmlEscape(std::string_view s) { return EscapeText(s); }

std::string HtmlHeading(std::string_view s) { return HeadingText(s); }

std::string Base64(std::string_view bytes) { return EncodeBase64(bytes); }

std::string HtmlPageStart(const std::string& title) {
  return "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
         "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>" +
         EscapeText(title) + "</title>\n" + kStyle + "</head>\n<body>\n";
}

std::string HtmlPageEnd() { return std::string(kLoadCheckScript) + "</body>\n</html>\n"; }

fs::path WriteRunReport(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) throw InputError(dir, 0, "no such folder (expected a run folder)");
  if (!fs::is_directory(dir, ec)) throw InputError(dir, 0, "not a folder (expected a run folder)");
  const fs::path summary_path = dir / "summary.json";
  if (!fs::exists(summary_path, ec)) {
    throw InputError(summary_path, 0, "missing: not the folder of a foresight run");
  }
  json summary;
  try {
    summary = json::parse(ReadFile(summary_path));
  } catch (const json::parse_error& e) {
    throw InputError(summary_path, 0, std::string("malformed JSON: ") + e.what());
  }
  if (!summary.is_object()) {
    throw InputError(summary_path, 0, "not a run summary (expected a JSON object)");
  }

  const fs::path scenario_path = dir / "scenario.yaml";
  const bool have_scenario = fs::is_regular_file(scenario_path, ec);
  const std::string scenario_yaml = have_scenario ? ReadFile(scenario_path) : "";
  const std::string name = ScenarioName(scenario_yaml, dir);
  const bool complete = summary.value("complete", false);

  std::string html = HtmlPageStart("foresight run: " + name);
  html += "<h1>Run: " + EscapeText(name) + "</h1>\n<p class=\"sub\">controller <b>" +
          EscapeText(summary.value("controller_mode", std::string("?"))) + "</b>, forecaster <b>" +
          EscapeText(summary.value("forecaster", std::string("?"))) + "</b>, folder <code>" +
          EscapeText(fs::absolute(dir).lexically_normal().string()) + "</code>" +
          (complete ? ", <span class=\"complete\">complete</span>" : "") + "</p>\n";
  if (!complete) {
    std::string why = summary.contains("error") && summary["error"].is_string()
                          ? summary["error"].get<std::string>()
                          : std::string("no reason given");
    std::string t_end = summary.contains("t_end") && summary["t_end"].is_number()
                            ? FormatNumber(summary["t_end"]) + " s"
                            : std::string("an unknown time");
    html +=
        "<div class=\"incomplete\" id=\"incomplete\">INCOMPLETE RUN: summary.json says "
        "\"complete\": false (" +
        EscapeText(why) + "). Every number below covers only the simulated time up to " +
        EscapeText(t_end) + ".</div>\n";
  }

  html += "<h2 id=\"timeline\">Timeline</h2>\n";
  const fs::path timeline = dir / "timeline.png";
  if (fs::is_regular_file(timeline, ec)) {
    html +=
        "<img class=\"timeline\" alt=\"timeline of the run (timeline.png)\" src=\"data:image/"
        "png;base64," +
        EncodeBase64(ReadFile(timeline)) + "\">\n";
  } else {
    html +=
        "<p class=\"note\">no timeline.png in this folder (written by foresight run unless "
        "--no-plots, when /usr/bin/python3 has matplotlib)</p>\n";
  }

  html += "<h2 id=\"video\">Video</h2>\n";
  if (fs::is_regular_file(dir / "video.mp4", ec)) {
    html += "<video src=\"video.mp4\" controls preload=\"auto\" width=\"640\"></video>\n";
  } else {
    std::string why = "not requested (--no-video or recording.video: false)";
    if (summary.contains("video") && summary["video"].is_object()) {
      const json& v = summary["video"];
      if (v.value("requested", false)) why = "requested but not written";
      if (v.contains("error") && v["error"].is_string() && !v["error"].get<std::string>().empty())
        why += ": " + v["error"].get<std::string>();
    }
    html += "<p class=\"note\">no video.mp4 in this folder: " + EscapeText(why) + "</p>\n";
  }
  if (summary.contains("video") && summary["video"].is_object()) {
    html += KeyValueTable(summary["video"]);
  }

  html += "<h2 id=\"summary\">Summary</h2>\n<div class=\"grid\">\n";
  std::set<std::string> used = {"video"};
  for (const Group& group : Groups()) html += GroupTable(summary, group, &used);
  html += "</div>\n";

  auto find = [&](const char* key) -> const json* {
    used.insert(key);
    return summary.contains(key) ? &summary[key] : nullptr;
  };
  const json* n_by_cause = find("n_pstop_by_cause");
  const json* t_by_cause = find("pstop_time_by_cause");
  if (n_by_cause != nullptr || t_by_cause != nullptr) {
    html += "<h3>Protective stops by cause</h3>\n" +
            JoinedTable("cause",
                        {{"n_pstop_by_cause", n_by_cause}, {"pstop_time_by_cause", t_by_cause}});
  }
  const json* d_by_part = find("d_min_by_part");
  const json* e_by_part = find("contact_energy_ratio_by_part");
  if (d_by_part != nullptr || e_by_part != nullptr) {
    html += "<h3>By body part</h3>\n" +
            JoinedTable("part", {{"d_min_by_part", d_by_part},
                                 {"contact_energy_ratio_by_part", e_by_part}});
  }
  if (const json* stops = find("stops")) html += "<h3>Protective stops</h3>\n" + ListTable(*stops);
  if (const json* attempts = find("reroute_attempts")) {
    html += "<h3>Reroute attempts</h3>\n" + ListTable(*attempts);
  }

  if (const json* p = find("prediction"); p != nullptr && p->is_object()) {
    html += "<h2 id=\"prediction\">Prediction</h2>\n";
    json scalars = *p;
    scalars.erase("horizons");
    html += KeyValueTable(scalars);
    if (p->contains("horizons") && (*p)["horizons"].is_object()) {
      json rows = json::array();
      for (const auto& [horizon, values] : (*p)["horizons"].items()) {
        json row = {{"horizon [s]", horizon}};
        if (values.is_object()) row.update(values);
        rows.push_back(row);
      }
      html += "<h3>Per horizon</h3>\n" + ListTable(rows);
    }
  }

  json other = json::object();
  for (const auto& [key, value] : summary.items()) {
    if (!used.count(key)) other[key] = value;
  }
  if (!other.empty()) html += "<h2 id=\"other\">Other</h2>\n" + KeyValueTable(other);

  html += "<h2 id=\"scenario\">Scenario</h2>\n";
  if (have_scenario) {
    html +=
        "<p class=\"sub\">scenario.yaml (the resolved scenario, every default filled "
        "in)</p>\n<pre>" +
        EscapeText(scenario_yaml) + "</pre>\n";
  } else {
    html += "<p class=\"note\">no scenario.yaml in this folder</p>\n";
  }
  html += HtmlPageEnd();

  const fs::path out = dir / "report.html";
  WriteFileAtomically(out, html);
  return out;
}

DerivedRunOutputs WriteDerivedRunOutputs(const fs::path& dir, bool plots) {
  DerivedRunOutputs derived;
  if (plots) {
    const PlotScriptResult result = RunPlotScript("plot_timeline.py", dir, /*capture_output=*/true);
    derived.timeline = result.written();
    if (!result.written()) {
      derived.notes.push_back(
          std::string("timeline.png ") +
          (result.status == PlotScriptResult::Status::kSkipped ? "skipped" : "failed") + ": " +
          result.reason);
    }
  }
  try {
    WriteRunReport(dir);
    derived.report = true;
  } catch (const std::exception& e) {
    derived.notes.push_back(std::string("report.html failed: ") + e.what());
  }
  return derived;
}

void AddDerivedRunOutputs(bool plots, RunOptions* options, DerivedRunOutputs* derived) {
  options->after_outputs = [dir = options->out_dir, plots, derived](const RunSummary&) {
    *derived = WriteDerivedRunOutputs(dir, plots);
  };
  options->derived_outputs = {"report.html"};
  if (plots) options->derived_outputs.push_back("timeline.png");
}

}  // namespace foresight::sim
