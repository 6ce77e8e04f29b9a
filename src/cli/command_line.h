// The command line a subcommand was given, rebuilt from CLI11's parse results (for provenance:
// a model's `command`, a sweep's report).
#pragma once

#include <CLI/CLI.hpp>
#include <sstream>
#include <string>

namespace foresight::cli {

/// "foresight <name>" followed by every option given (positionals as their values only).
inline std::string CommandLineOf(const CLI::App& cmd) {
  std::ostringstream line;
  line << "foresight " << cmd.get_name();
  for (const CLI::Option* opt : cmd.get_options()) {
    if (opt->count() == 0 || opt->get_name() == "--help") continue;
    const bool positional = opt->get_name().rfind('-', 0) != 0;
    if (!positional) line << " " << opt->get_name();
    for (const auto& r : opt->results()) {
      if (positional || opt->get_items_expected_max() != 0) line << " " << r;
    }
  }
  return line.str();
}

}  // namespace foresight::cli
