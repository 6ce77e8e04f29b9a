// Running the matplotlib scripts of scripts/ (plot_eval.py from `foresight eval`,
// plot_timeline.py from `foresight run`): where a script is, whether Debian's python3 with
// matplotlib is there, and running it without letting a plot failure fail the command.
#pragma once

#include <filesystem>
#include <string>

namespace foresight::sim {

/// The interpreter the scripts are written for (a pyenv `python3` on PATH may lack matplotlib).
inline constexpr const char* kPlotPython = "/usr/bin/python3";

/// scripts/<name>: relative to the current directory, else in FindShareDir("scripts") (the
/// source tree's scripts/, or <prefix>/share/foresight/scripts when installed). Empty if neither
/// exists.
std::filesystem::path FindPlotScript(const std::string& name);

/// What became of one plot script run.
struct PlotScriptResult {
  enum class Status { kWritten, kSkipped, kFailed };
  Status status = Status::kSkipped;
  /// Why it was skipped or how it failed (one line; empty when written).
  std::string reason;
  bool written() const { return status == Status::kWritten; }
};

/// Runs `/usr/bin/python3 scripts/<name> DIR`. Skipped (not an error) when the script or python3
/// with matplotlib is missing. With capture_output the script's stdout and stderr are kept out of
/// ours and the last line of them becomes the reason of a failure; otherwise they pass through.
PlotScriptResult RunPlotScript(const std::string& name, const std::filesystem::path& dir,
                               bool capture_output);

}  // namespace foresight::sim
