// Wires every subcommand into the program.
#include "commands.h"

namespace foresight::cli {

void SetupAllCommands(CLI::App& app) {
  SetupInfoCommand(app);
  SetupTrainCommand(app);
  SetupPredictCommand(app);
  SetupValidateCommand(app);
  SetupRunCommand(app);
  SetupEvalCommand(app);
  SetupReportCommand(app);
  SetupCompareCommand(app);
  SetupSweepCommand(app);
}

}  // namespace foresight::cli
