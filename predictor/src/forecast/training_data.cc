// Implementation of foresight/predictor/training_data.h.
#include "foresight/predictor/training_data.h"

#include <algorithm>
#include <cmath>

#include "foresight/predictor/error.h"

namespace foresight {

namespace {

// The trainer's form of a series: (G x T) row-major floats, window starts as int64.
GpTrainingData ToGpTrainingData(const TrainingSeries& series, const std::vector<long>& starts) {
  GpTrainingData data;
  data.input_size = series.window.num_input_frames;
  data.output_size = series.window.num_output_frames;
  data.series = series.values.transpose().cast<float>();
  data.window_starts.assign(starts.begin(), starts.end());
  return data;
}

}  // namespace

MotionSet LoadMotionsOfActions(const std::filesystem::path& root,
                               const std::vector<std::string>& subjects,
                               const std::vector<std::string>& actions,
                               const LoadOptions& options) {
  MotionSet set = LoadMotions(root, subjects, options);
  if (actions.empty()) return set;
  auto keep = [&](const SequenceId& id) {
    return std::find(actions.begin(), actions.end(), id.action) != actions.end();
  };
  MotionSet out;
  for (auto& m : set.motions) {
    if (keep(m.id)) out.motions.push_back(std::move(m));
  }
  for (auto& id : set.missing) {
    if (keep(id)) out.missing.push_back(id);
  }
  for (auto& id : set.excluded) {
    if (keep(id)) out.excluded.push_back(id);
  }
  return out;
}

bool TrainingDataRequest::IsValid(std::string* error) const {
  std::string e;
  if (val_from != "test" && val_from != "train" && val_from != "none") {
    e = "TrainingDataRequest::val_from = '" + val_from + "'; must be test, train or none";
  } else if (val_stride < 1) {
    e = "TrainingDataRequest::val_stride = " + std::to_string(val_stride) + "; must be >= 1";
  } else if (!(val_fraction > 0.0 && val_fraction < 1.0)) {
    e = "TrainingDataRequest::val_fraction = " + std::to_string(val_fraction) +
        "; must be in (0, 1)";
  }
  for (const auto& a : actions) {
    const auto& all = ArchiveActions();
    if (e.empty() && std::find(all.begin(), all.end(), a) == all.end()) {
      e = "unknown action '" + a + "'; expected one of: " + JoinStrings(all, ", ");
    }
  }
  for (const auto& s : subjects) {
    const auto& all = ArchiveSubjects();
    if (e.empty() && std::find(all.begin(), all.end(), s) == all.end()) {
      e = "unknown subject '" + s + "'; expected one of: " + JoinStrings(all, ", ");
    }
  }
  if (error != nullptr) *error = e;
  return e.empty();
}

PreparedTrainingData PrepareTrainingData(const std::filesystem::path& root,
                                         const TrainingDataRequest& request) {
  std::string error;
  if (!request.IsValid(&error)) throw InputError(error);
  PreparedTrainingData out;
  out.training_subjects =
      request.subjects.empty() ? TrainingSubjects(request.protocol) : request.subjects;
  const MotionSet train_set = LoadMotionsOfActions(root, out.training_subjects, request.actions);
  if (train_set.motions.empty()) {
    throw InputError(
        root, 0,
        "no training sequences for subjects " + JoinStrings(out.training_subjects) +
            (request.actions.empty() ? "" : " and actions " + JoinStrings(request.actions)));
  }
  for (const auto& m : train_set.motions) out.training_files.push_back(m.id.ToString());
  out.missing = train_set.missing;
  out.norm = CalcFeatureNormalization(request.representation, train_set);
  const WindowOptions window = DefaultWindowOptions(request.protocol);
  const TrainingSeries series = BuildTrainingSeries(train_set, out.norm, window);

  std::vector<long> train_starts, val_starts;
  if (request.val_from == "train") {
    // Hold out the tail of every sequence: a training window never reaches past the cut, and
    // validation windows start at or after it.
    for (int s = 0; s + 1 < static_cast<int>(series.sequence_offset.size()); ++s) {
      const long begin = series.sequence_offset[s], end = series.sequence_offset[s + 1];
      const long cut =
          begin + static_cast<long>(std::floor((1.0 - request.val_fraction) * (end - begin)));
      for (long start : series.window_starts) {
        if (start < begin || start >= end) continue;
        if (start + window.length() <= cut) {
          train_starts.push_back(start);
        } else if (start >= cut && (start - cut) % request.val_stride == 0) {
          val_starts.push_back(start);
        }
      }
    }
    out.train = ToGpTrainingData(series, train_starts);
    out.val = ToGpTrainingData(series, val_starts);
    out.validation = "held-out last " +
                     std::to_string(static_cast<int>(100 * request.val_fraction)) +
                     " % of every training sequence, every " + std::to_string(request.val_stride) +
                     "th frame (no test subjects)";
  } else {
    train_starts = series.window_starts;
    out.train = ToGpTrainingData(series, train_starts);
    if (request.val_from == "test") {
      const MotionSet test_set =
          LoadMotionsOfActions(root, TestSubjects(request.protocol), request.actions);
      WindowOptions val_window = window;
      val_window.stride = request.val_stride;
      const TrainingSeries val = BuildTrainingSeries(test_set, out.norm, val_window);
      out.val = ToGpTrainingData(val, val.window_starts);
      out.validation = "test subjects " + JoinStrings(TestSubjects(request.protocol)) + ", every " +
                       std::to_string(request.val_stride) + "th frame (the paper's choice)";
    } else {
      out.val = ToGpTrainingData(series, {});
      out.validation = "none";
    }
  }
  if (out.train.num_windows() == 0) {
    throw InputError(root, 0, "no training windows: the sequences are shorter than H + F frames");
  }
  return out;
}

std::string JoinStrings(const std::vector<std::string>& parts, const std::string& separator) {
  std::string out;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    if (i > 0) out += separator;
    out += parts[i];
  }
  return out;
}

}  // namespace foresight
