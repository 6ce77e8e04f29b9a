// Every subcommand's setup function. Add a line here and one in commands.cc per subcommand.
#pragma once

#include <CLI/CLI.hpp>

namespace foresight::cli {

void SetupInfoCommand(CLI::App& app);
void SetupTrainCommand(CLI::App& app);
void SetupPredictCommand(CLI::App& app);
void SetupValidateCommand(CLI::App& app);
void SetupRunCommand(CLI::App& app);
void SetupEvalCommand(CLI::App& app);
void SetupReportCommand(CLI::App& app);
void SetupCompareCommand(CLI::App& app);
void SetupSweepCommand(CLI::App& app);

/// Calls every Setup*Command above.
void SetupAllCommands(CLI::App& app);

}  // namespace foresight::cli
