// report.html of a run folder (`foresight report RUN_DIR`, and the end of every `foresight run` and
// of the Python module's runs):
// one self-contained page to look at a run: the timeline (timeline.png inlined as a data: URI),
// the video (video.mp4 referenced relatively: inlining megabytes of base64 would make the page
// slow to open), summary.json as tables with the unit of every number, and the scenario. No
// network, no external scripts, fonts or style sheets, so the folder can be copied or attached
// as it is. A tiny inline script sets <body data-loaded="ok"> once the images have decoded and the
// video's first frame has decoded ("error" otherwise), and data-images / data-video to what
// they came to, and data-wide to the number of wide-table boxes (class "scroll") whose table is
// wider than the page: what the browser test reads.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "foresight/sim/run.h"

namespace foresight::sim {

/// The pieces every page of ours shares (report.html, sweep.html).
std::string HtmlEscape(std::string_view s);
/// A column heading: HtmlEscape(s) with a line-break opportunity (<wbr>) after every '_'.
std::string HtmlHeading(std::string_view s);
std::string Base64(std::string_view bytes);
/// "<!DOCTYPE html> ... <body>" with the shared style sheet and title.
std::string HtmlPageStart(const std::string& title);
/// The inline load check the browser test reads (data-loaded, data-images, data-video,
/// data-wide), then "</body></html>".
std::string HtmlPageEnd();

/// Writes dir/report.html atomically from dir/summary.json (required), scenario.yaml,
/// timeline.png and video.mp4 (each optional) and returns its path.
/// @throws InputError naming dir if it is not a folder, or summary.json if it is missing, not
/// JSON or not a JSON object
std::filesystem::path WriteRunReport(const std::filesystem::path& dir);

/// What became of the outputs a run derives from its log.csv and summary.json.
struct DerivedRunOutputs {
  bool timeline = false;           ///< timeline.png written
  bool report = false;             ///< report.html written
  std::vector<std::string> notes;  ///< one line each: a skipped or failed output
};

/// Writes dir/timeline.png (scripts/plot_timeline.py, plot_script.h; only with plots) and then
/// dir/report.html, which inlines it. Neither fails the run: a skip or a failure is a note.
DerivedRunOutputs WriteDerivedRunOutputs(const std::filesystem::path& dir, bool plots);

/// Makes a run write them too, as `foresight run` does: sets options->after_outputs (called while
/// the run still holds its folder; the result goes to *derived, which must outlive the run) and
/// options->derived_outputs (their names, so a previous run's copies are replaced silently).
void AddDerivedRunOutputs(bool plots, RunOptions* options, DerivedRunOutputs* derived);

}  // namespace foresight::sim
