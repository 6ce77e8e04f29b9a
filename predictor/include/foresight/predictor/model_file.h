// The trained predictor as one self-describing file (issue 3 "Model file").
//
// Layout (little-endian):
//   8 bytes   magic "FSGPMDL\n"
//   u32       format version (kModelFormatVersion)
//   u64       n_json, then n_json bytes of JSON: format version, GpConfig, number of groups,
//             representation, window (H, F), active features, normalisation statistics (exact
//             doubles), provenance (protocol, training subjects and files, validation set, seed,
//             epochs, command line)
//   u64       n_params, then n_params doubles: GpParameters::data() (all groups' flat blocks)
//   u32       CRC-32 (zlib) of every preceding byte
// Loading checks the magic, the version, every size against the configuration, and the
// checksum, and names what is wrong. Files are written atomically.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/gp.h"

namespace foresight {

inline constexpr std::uint32_t kModelFormatVersion = 1;

/// Where a model came from: enough to reproduce it and to say in every report what it saw.
struct ModelProvenance {
  std::string protocol = "p1";                 ///< "p1" or "p2"
  std::vector<std::string> training_subjects;  ///< e.g. S1 S5 S6 S7 S8
  std::vector<std::string> training_files;     ///< "S1/walking_1", ... (canonical order)
  long num_training_windows = 0;
  std::string validation = "";  ///< "test-subjects every 100th frame", "train"...
  std::uint64_t seed = 0;
  int epochs = 0;
  int best_epoch = 0;
  double best_val_nll = 0.0;
  double train_seconds = 0.0;
  std::string command;  ///< the command line that trained it
};

/// Everything a forecast needs: GP parameters, which features they model and how they are
/// normalised, the window shape, and provenance.
struct PredictorModel {
  GpParameters params{GpConfig{}, 0};
  FeatureNormalization norm;
  WindowOptions window;
  ModelProvenance provenance;

  /// Sizes agree: params groups = norm groups, config H/F = window H/F. False with *error.
  bool IsValid(std::string* error) const;
};

/// Writes model to path atomically. @throws std::invalid_argument if !model.IsValid(),
/// InputError if the file cannot be written.
void SavePredictorModel(const PredictorModel& model, const std::filesystem::path& path);

/// Reads a model file. @throws InputError naming the file and the problem: not a model file,
/// unsupported version, truncated, checksum mismatch, sizes that do not match the configuration,
/// bad JSON fields.
PredictorModel LoadPredictorModel(const std::filesystem::path& path);

}  // namespace foresight
