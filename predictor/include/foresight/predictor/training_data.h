// From the archive to the GP trainer's input: which sequences train and validate a model, their
// normalisation, and the windows in the trainer's form (train.h GpTrainingData).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/train.h"

namespace foresight {

/// What to train on.
struct TrainingDataRequest {
  Protocol protocol = Protocol::kP1;
  Representation representation = Representation::kSixD;
  std::vector<std::string> subjects;  ///< training subjects; empty = TrainingSubjects(protocol)
  std::vector<std::string> actions;   ///< only these actions; empty = all 15
  /// "test": windows of the protocol's test subjects every val_stride frames (the paper's
  /// validation set; it sees test subjects, so say so in reports). "train": the last
  /// val_fraction of every training sequence is held out (no training window reaches into it).
  /// "none": no validation set.
  std::string val_from = "test";
  int val_stride = 100;
  double val_fraction = 0.1;
  /// False with *error naming the field.
  bool IsValid(std::string* error) const;
};

struct PreparedTrainingData {
  FeatureNormalization norm;                   ///< over the training frames
  GpTrainingData train;                        ///< G groups, training windows (stride 1)
  GpTrainingData val;                          ///< validation windows (may be empty)
  std::vector<std::string> training_subjects;  ///< as used
  std::vector<std::string> training_files;     ///< "S1/walking_1", ..., canonical order
  std::vector<SequenceId> missing;             ///< training sequences absent from the archive
  std::string validation;                      ///< a sentence saying what validates the model
};

/// Loads, normalises and windows the data of request from the archive at root.
/// @throws InputError on bad input, or if no training window remains.
PreparedTrainingData PrepareTrainingData(const std::filesystem::path& root,
                                         const TrainingDataRequest& request);

/// LoadMotions of subjects, only the sequences (present, missing or excluded) of the given actions
/// (all when empty).
MotionSet LoadMotionsOfActions(const std::filesystem::path& root,
                               const std::vector<std::string>& subjects,
                               const std::vector<std::string>& actions,
                               const LoadOptions& options = {});

/// "a b c" (or with another separator).
std::string JoinStrings(const std::vector<std::string>& parts, const std::string& separator = " ");

}  // namespace foresight
