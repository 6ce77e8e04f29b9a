// `foresight info`: what the data archive holds (placeholder until the motion pipeline lands).
#include <cstdio>
#include <memory>
#include <string>

#include "commands.h"
#include "foresight/predictor/motion_io.h"

namespace foresight::cli {

void SetupInfoCommand(CLI::App& app) {
  auto data = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand("info", "Describe the Human3.6M archive (and a model file)");
  cmd->add_option("--data", *data, "Dataset root (default: $H36M_DIR, else ../shared/data/h3.6m)");
  cmd->callback([data]() {
    const auto root = ResolveDataRoot(*data);
    std::printf("data root: %s\n", root.c_str());
  });
}

}  // namespace foresight::cli
