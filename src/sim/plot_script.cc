// RunPlotScript and FindPlotScript (plot_script.h).
#include "foresight/sim/plot_script.h"

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>

#include "foresight/sim/share_dir.h"

namespace foresight::sim {

namespace {

// Single-quoted for /bin/sh, so that any path (spaces, quotes) reaches the script unchanged.
std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') {
      q += "'\\''";
    } else {
      q += c;
    }
  }
  q += "'";
  return q;
}

std::string LastLine(const std::string& text) {
  std::string::size_type end = text.find_last_not_of("\r\n");
  if (end == std::string::npos) return "";
  const std::string::size_type begin = text.rfind('\n', end);
  return text.substr(begin == std::string::npos ? 0 : begin + 1, end + 1 - (begin + 1));
}

}  // namespace

std::filesystem::path FindPlotScript(const std::string& name) {
  const std::filesystem::path candidates[] = {std::filesystem::path("scripts") / name,
                                              FindShareDir("scripts") / name};
  std::error_code ec;
  for (const auto& p : candidates) {
    if (std::filesystem::exists(p, ec)) return std::filesystem::absolute(p, ec);
  }
  return {};
}

PlotScriptResult RunPlotScript(const std::string& name, const std::filesystem::path& dir,
                               bool capture_output) {
  using Status = PlotScriptResult::Status;
  const std::filesystem::path script = FindPlotScript(name);
  if (script.empty()) return {Status::kSkipped, "scripts/" + name + " not found"};
  std::error_code ec;
  if (!std::filesystem::exists(kPlotPython, ec)) {
    return {Status::kSkipped,
            std::string(kPlotPython) + " is missing (apt install python3-matplotlib)"};
  }
  const std::string check = std::string(kPlotPython) + " -c 'import matplotlib' >/dev/null 2>&1";
  if (std::system(check.c_str()) != 0) {
    return {Status::kSkipped,
            std::string(kPlotPython) + " has no matplotlib (apt install python3-matplotlib)"};
  }
  const std::string cmd =
      std::string(kPlotPython) + " " + ShellQuote(script.string()) + " " + ShellQuote(dir.string());
  int status = 0;
  std::string output;
  std::fflush(stdout);  // keep our lines before the script's
  if (capture_output) {
    FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
    if (pipe == nullptr) return {Status::kFailed, "cannot start " + cmd};
    char buffer[4096];
    std::size_t n;
    while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) output.append(buffer, n);
    status = pclose(pipe);
  } else {
    status = std::system(cmd.c_str());
  }
  if (status != -1 && WIFEXITED(status) && WEXITSTATUS(status) == 0) return {Status::kWritten, ""};
  std::string reason = name + " failed";
  if (status != -1 && WIFEXITED(status)) {
    reason += " (exit code " + std::to_string(WEXITSTATUS(status)) + ")";
  } else if (status != -1 && WIFSIGNALED(status)) {
    reason += " (signal " + std::to_string(WTERMSIG(status)) + ")";
  }
  const std::string last = LastLine(output);
  if (!last.empty()) reason += ": " + last;
  return {Status::kFailed, reason};
}

}  // namespace foresight::sim
