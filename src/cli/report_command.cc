// `foresight report RUN_DIR`: (re)writes RUN_DIR/report.html from the run's outputs
// (sim/run_report.h); `foresight run` writes it at its end too. A folder that is not a run's
// (missing, no summary.json, malformed JSON) is an InputError naming the folder or file: exit
// code 2.
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "foresight/sim/run_report.h"

namespace foresight::cli {

void SetupReportCommand(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "report",
      "Write RUN_DIR/report.html: one self-contained page (no network) with the timeline, the "
      "video, summary.json as tables with units, and the scenario");
  // No CLI11 existence check: a bad folder is our InputError (exit 2, the file named).
  cmd->add_option("run_dir", *dir, "A folder written by 'foresight run'")->required();
  cmd->callback([dir]() { std::printf("wrote %s\n", sim::WriteRunReport(*dir).string().c_str()); });
}

}  // namespace foresight::cli
