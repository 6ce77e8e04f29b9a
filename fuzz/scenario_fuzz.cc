// Fuzz harness for the scenario reader, along `foresight validate`'s path (validate_command.cc):
// ResolveDataRoot, ReadScenario on the input as a file, ResolveModelPath when a forecaster is on
// (loading the model is model_file_fuzz's part: the default model, 2 MB, would dominate every
// input) and WriteScenarioYaml (`--print`); then DrawScenarioVariations, what `foresight run`
// does next with it. The data root is a scratch one, so the recording checks run without the
// archive: S9 and S11, every action and subaction, 601 frames of zeros (12 s, the longest seed).
// InputError is the documented answer to a bad scenario and is caught; anything else is a defect,
// and so is a broken promise of scenario.h: WriteScenarioYaml's output must read back to the same
// text, and a drawn start frame must lie in its range.
#include <cstdint>
#include <fstream>
#include <string>

#include "foresight/predictor/error.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/scenario.h"
#include "fuzz_util.h"

namespace {

constexpr int kFramesPerRecording = 601;

const std::filesystem::path& DataRoot() {
  static const std::filesystem::path root = [] {
    const std::filesystem::path r = foresight::fuzz::ScratchFolder() / "data";
    std::string line;
    for (int k = 0; k < foresight::kArchiveValuesPerFrame; ++k) line += k == 0 ? "0" : ",0";
    line += '\n';
    for (const char* subject : {"S9", "S11"}) {
      std::filesystem::create_directories(r / "dataset" / subject);
      for (const std::string& action : foresight::ArchiveActions()) {
        for (const char* sub : {"1", "2"}) {
          std::ofstream out(r / "dataset" / subject / (action + "_" + sub + ".txt"));
          for (int f = 0; f < kFramesPerRecording; ++f) out << line;
        }
      }
    }
    return r;
  }();
  return root;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace sim = foresight::sim;
  const std::filesystem::path path = foresight::fuzz::WriteScratchFile("input.yaml", data, size);
  sim::Scenario scenario;
  try {
    scenario = sim::ReadScenario(path, foresight::ResolveDataRoot(DataRoot().string()));
    if (scenario.predictor.forecaster != sim::ForecasterKind::kNone) {
      sim::ResolveModelPath(scenario.predictor.model, scenario.source);
    }
  } catch (const foresight::InputError&) {
    return 0;
  }
  // A valid scenario from here on: no error is expected.
  const std::string yaml = sim::WriteScenarioYaml(scenario);
  if (sim::WriteScenarioYaml(sim::ParseScenario(yaml, "resolved.yaml")) != yaml) {
    foresight::fuzz::Fail("WriteScenarioYaml's output reads back differently:\n" + yaml);
  }
  const sim::Scenario drawn = sim::DrawScenarioVariations(scenario);
  if (const auto& range = scenario.vary.start_frame;
      range && !(drawn.data.start_frame >= range->lo && drawn.data.start_frame <= range->hi)) {
    foresight::fuzz::Fail("start frame " + std::to_string(drawn.data.start_frame) +
                          " drawn outside its range");
  }
  return 0;
}
