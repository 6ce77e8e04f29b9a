// `foresight validate SCENARIO.yaml [--data DIR]`: reads and checks a scenario exactly as
// `foresight run` does before it starts (scenario.h), then prints "ok". A bad scenario is an
// InputError "file:line:col: problem", which main() prints and maps to exit code 2. The
// predictor's model file is loaded and checked against the scenario too.
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/scenario.h"

namespace foresight::cli {

namespace {

struct ValidateCommandOptions {
  std::string scenario;         ///< the scenario file
  std::string data;             ///< dataset root flag (empty: $H36M_DIR, else the default)
  bool print_resolved = false;  ///< also print the resolved scenario (defaults filled in)
};

void RunValidateCommand(const ValidateCommandOptions& options) {
  const auto root = ResolveDataRoot(options.data);
  const sim::Scenario scenario = sim::ReadScenario(options.scenario, root);
  if (scenario.predictor.forecaster != sim::ForecasterKind::kNone) {
    sim::LoadScenarioModel(scenario.predictor, scenario.source);
  }
  if (options.print_resolved) std::fputs(sim::WriteScenarioYaml(scenario).c_str(), stdout);
  std::printf("ok\n");
}

}  // namespace

void SetupValidateCommand(CLI::App& app) {
  auto options = std::make_shared<ValidateCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "validate", "Check a scenario file (keys, types, ranges, the recording) without running it");
  cmd->add_option("scenario", options->scenario, "Scenario YAML file")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--data", options->data,
                  "Dataset root (default: $H36M_DIR, else ../shared/data/h3.6m)")
      ->check(CLI::ExistingDirectory);
  cmd->add_flag("--print", options->print_resolved,
                "Also print the resolved scenario as YAML (every key, defaults filled in)");
  cmd->callback([options]() { RunValidateCommand(*options); });
}

}  // namespace foresight::cli
