// The foresight command-line program: one executable, git-style subcommands. Each subcommand
// lives in <name>_command.{h,cc} with a Setup<Name>Command(CLI::App&) that binds its flags and
// installs its callback. main() only wires them up and maps errors to exit codes:
//   0 success, 1 unexpected failure, 2 bad input (InputError), CLI11's codes for bad flags.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>

#include "commands.h"
#include "foresight/predictor/allocator.h"
#include "foresight/predictor/error.h"

int main(int argc, char** argv) {
  foresight::ConfigureAllocatorForBatchWork();
  CLI::App app{
      "foresight: GP forecasts of human motion and speed-and-separation monitoring of a robot "
      "arm, in simulation.\nData: --data DIR, else $H36M_DIR, else ../shared/data/h3.6m."};
  app.set_version_flag("--version", "foresight " FORESIGHT_VERSION);  // project() VERSION
  app.require_subcommand(1);
  foresight::cli::SetupAllCommands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const foresight::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
