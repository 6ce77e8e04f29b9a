// Implementation of foresight/predictor/dataset.h.
#include "foresight/predictor/dataset.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <exception>
#include <map>
#include <thread>

#include "foresight/predictor/error.h"

namespace foresight {

namespace {

std::string FieldError(const char* type, const char* field, long value, const char* constraint) {
  return std::string(type) + "::" + field + " = " + std::to_string(value) + "; " + constraint;
}

// Throws std::invalid_argument with IsValid's message unless options are valid.
template <typename Options>
void ThrowUnlessValid(const Options& options) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
}

const std::array<bool, kNumJoints>& IsStaticJoint() {
  static const std::array<bool, kNumJoints> is_static = [] {
    std::array<bool, kNumJoints> s{};
    for (int j : StaticJoints()) s[j] = true;
    return s;
  }();
  return is_static;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Protocols

std::string ProtocolToString(Protocol protocol) { return protocol == Protocol::kP1 ? "p1" : "p2"; }

Protocol StringToProtocol(std::string_view name) {
  if (name == "p1" || name == "P1") return Protocol::kP1;
  if (name == "p2" || name == "P2") return Protocol::kP2;
  throw InputError("unknown protocol '" + std::string(name) + "'; expected one of: p1, p2");
}

const std::vector<std::string>& TrainingSubjects(Protocol protocol) {
  static const std::vector<std::string> p1 = {"S1", "S5", "S6", "S7", "S8"};
  static const std::vector<std::string> p2 = {"S1", "S6", "S7", "S8", "S9", "S11"};
  return protocol == Protocol::kP1 ? p1 : p2;
}

const std::vector<std::string>& TestSubjects(Protocol protocol) {
  static const std::vector<std::string> p1 = {"S9", "S11"};
  static const std::vector<std::string> p2 = {"S5"};
  return protocol == Protocol::kP1 ? p1 : p2;
}

// ---------------------------------------------------------------------------------------------
// Windows

bool WindowOptions::IsValid(std::string* error) const {
  std::string e;
  if (num_input_frames <= 0) {
    e = FieldError("WindowOptions", "num_input_frames", num_input_frames, "must be > 0");
  } else if (num_output_frames <= 0) {
    e = FieldError("WindowOptions", "num_output_frames", num_output_frames, "must be > 0");
  } else if (stride <= 0) {
    e = FieldError("WindowOptions", "stride", stride, "must be > 0");
  }
  if (error != nullptr) *error = e;
  return e.empty();
}

WindowOptions DefaultWindowOptions(Protocol protocol) {
  return protocol == Protocol::kP1 ? WindowOptions{12, 50, 1, false}
                                   : WindowOptions{50, 25, 1, false};
}

int CountWindows(int num_frames, const WindowOptions& options) {
  ThrowUnlessValid(options);
  // Starts s with s < bound.
  const int bound = num_frames - options.length() + (options.strict_bound ? 0 : 1);
  if (bound <= 0) return 0;
  return (bound - 1) / options.stride + 1;
}

std::vector<int> WindowStarts(int num_frames, const WindowOptions& options) {
  const int n = CountWindows(num_frames, options);
  std::vector<int> starts(n);
  for (int i = 0; i < n; ++i) starts[i] = i * options.stride;
  return starts;
}

// ---------------------------------------------------------------------------------------------
// Loading

Eigen::MatrixXd DownsampleEvenFrames(const Eigen::Ref<const Eigen::MatrixXd>& values) {
  const Eigen::Index n = (values.cols() + 1) / 2;
  Eigen::MatrixXd out(values.rows(), n);
  for (Eigen::Index t = 0; t < n; ++t) out.col(t) = values.col(2 * t);
  return out;
}

Motion DownsampleTo25Hz(const Motion& motion) {
  FORESIGHT_THROW_UNLESS(motion.fps == kArchiveFps,
                         motion.id.ToString() + " is at " + std::to_string(motion.fps) + " fps");
  Motion out;
  out.id = motion.id;
  out.fps = motion.fps / 2.0;
  out.values = DownsampleEvenFrames(motion.values);
  return out;
}

bool IsExcludedSequence(const SequenceId& id) {
  return id.subject == "S11" && id.action == "directions" && id.subaction == 2;
}

std::vector<SequenceId> CanonicalSequenceIds(std::span<const std::string> subjects) {
  std::vector<SequenceId> ids;
  ids.reserve(subjects.size() * ArchiveActions().size() * 2);
  for (const std::string& subject : subjects) {
    for (const std::string& action : ArchiveActions()) {
      for (int sub = 1; sub <= 2; ++sub) ids.push_back(SequenceId{subject, action, sub});
    }
  }
  return ids;
}

bool LoadOptions::IsValid(std::string* error) const {
  std::string e;
  if (num_threads <= 0) e = FieldError("LoadOptions", "num_threads", num_threads, "must be > 0");
  if (error != nullptr) *error = e;
  return e.empty();
}

long MotionSet::num_frames() const {
  long n = 0;
  for (const Motion& m : motions) n += m.num_frames();
  return n;
}

int MotionSet::Find(const SequenceId& id) const {
  for (int i = 0; i < num_sequences(); ++i) {
    if (motions[i].id == id) return i;
  }
  return -1;
}

MotionSet LoadMotions(const std::filesystem::path& root, std::span<const std::string> subjects,
                      const LoadOptions& options) {
  ThrowUnlessValid(options);
  std::error_code ec;
  if (!std::filesystem::is_directory(root / "dataset", ec)) {
    throw InputError(root, 0, "no dataset/ folder here (expected <root>/dataset/S<k>/...)");
  }
  for (const std::string& subject : subjects) {
    if (!std::filesystem::is_directory(root / "dataset" / subject, ec)) {
      throw InputError(root / "dataset" / subject, 0, "no such folder (subject " + subject + ")");
    }
  }
  MotionSet set;
  std::vector<std::pair<SequenceId, std::filesystem::path>> present;
  for (const SequenceId& id : CanonicalSequenceIds(subjects)) {
    if (options.skip_excluded && IsExcludedSequence(id)) {
      set.excluded.push_back(id);
    } else if (auto file = FindSequenceFile(root, id)) {
      present.emplace_back(id, *file);
    } else {
      set.missing.push_back(id);
    }
  }

  // One task per file; every thread takes the next file. Errors are kept per file and the first
  // in canonical order is rethrown, so the outcome does not depend on the thread count.
  set.motions.resize(present.size());
  set.file_num_frames.resize(present.size());
  std::vector<std::exception_ptr> errors(present.size());
  std::atomic<size_t> next{0};
  auto worker = [&] {
    for (size_t i = next++; i < present.size(); i = next++) {
      try {
        Motion m;
        m.id = present[i].first;
        m.fps = kArchiveFps;
        m.values = ReadArchiveFile(present[i].second);
        set.file_num_frames[i] = m.num_frames();
        set.motions[i] = options.downsample_to_25hz ? DownsampleTo25Hz(m) : std::move(m);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  const int num_threads =
      static_cast<int>(std::min<size_t>(options.num_threads, std::max<size_t>(present.size(), 1)));
  std::vector<std::thread> threads;
  for (int t = 1; t < num_threads; ++t) threads.emplace_back(worker);
  worker();
  for (std::thread& t : threads) t.join();
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return set;
}

// ---------------------------------------------------------------------------------------------
// Features

int NumFeatures(Representation rep) { return (kNumJoints - 1) * RepresentationSize(rep); }

int FeatureIndex(Representation rep, int joint, int component) {
  const int d = RepresentationSize(rep);
  FORESIGHT_THROW_UNLESS(joint >= 1 && joint < kNumJoints, "joint " + std::to_string(joint));
  FORESIGHT_THROW_UNLESS(component >= 0 && component < d, "component " + std::to_string(component));
  return (joint - 1) * d + component;
}

Eigen::MatrixXd EncodeFeatures(Representation rep,
                               const Eigen::Ref<const Eigen::MatrixXd>& values) {
  FORESIGHT_THROW_UNLESS(values.rows() == kArchiveValuesPerFrame,
                         "values has " + std::to_string(values.rows()) + " rows, expected 99");
  const int d = RepresentationSize(rep);
  Eigen::MatrixXd features(NumFeatures(rep), values.cols());
  for (Eigen::Index t = 0; t < values.cols(); ++t) {
    for (int j = 1; j < kNumJoints; ++j) {
      const Eigen::Vector3d r = values.col(t).segment<3>(3 + 3 * j);
      double* out = features.col(t).data() + (j - 1) * d;
      switch (rep) {
        case Representation::kExpmap:
          out[0] = r[0];
          out[1] = r[1];
          out[2] = r[2];
          break;
        case Representation::kQuaternion: {
          // Straight from the exp-map, exactly (HT and MO turn the negated exp-map into a
          // quaternion the same way).
          const Eigen::Quaterniond q = ExpmapToQuaternion(r);
          out[0] = q.w();
          out[1] = q.x();
          out[2] = q.y();
          out[3] = q.z();
          break;
        }
        case Representation::kSixD:
          // From MA's matrix, as the reference pipeline did: the fixtures' normalisation
          // statistics match to the last digit (rotation.h ExpmapToRotation).
          EncodeRotation(rep, ExpmapToRotation(r), out);
          break;
      }
    }
  }
  return features;
}

std::vector<Eigen::Matrix3d> DecodeJointRotations(
    Representation rep, const Eigen::Ref<const Eigen::VectorXd>& features) {
  FORESIGHT_THROW_UNLESS(features.size() == NumFeatures(rep),
                         "features has " + std::to_string(features.size()) + " entries, expected " +
                             std::to_string(NumFeatures(rep)));
  const int d = RepresentationSize(rep);
  std::vector<Eigen::Matrix3d> R_PJ(kNumJoints, Eigen::Matrix3d::Identity());
  const auto& is_static = IsStaticJoint();
  for (int j = 1; j < kNumJoints; ++j) {
    if (!is_static[j]) R_PJ[j] = DecodeRotation(rep, features.data() + (j - 1) * d);
  }
  return R_PJ;
}

const Eigen::Matrix3Xd& CalcJointPositionsFromFeatures(
    const Skeleton& skeleton, Representation rep, const Eigen::Ref<const Eigen::VectorXd>& features,
    KinematicsData* data) {
  FORESIGHT_THROW_UNLESS(data != nullptr);
  const std::vector<Eigen::Matrix3d> R_PJ = DecodeJointRotations(rep, features);
  CalcForwardKinematics(skeleton, R_PJ, KinematicsOptions{}, data);
  return data->p_HJ;
}

// ---------------------------------------------------------------------------------------------
// Normalisation

bool FeatureNormalizationOptions::IsValid(std::string* error) const {
  std::string e;
  if (!(zero_variance_threshold >= 0.0) || !std::isfinite(zero_variance_threshold)) {
    e = "FeatureNormalizationOptions::zero_variance_threshold = " +
        std::to_string(zero_variance_threshold) + "; must be finite and >= 0";
  }
  if (error != nullptr) *error = e;
  return e.empty();
}

Eigen::MatrixXd FeatureNormalization::Normalize(
    const Eigen::Ref<const Eigen::MatrixXd>& features) const {
  FORESIGHT_THROW_UNLESS(features.rows() == num_features(),
                         "features has " + std::to_string(features.rows()) + " rows, expected " +
                             std::to_string(num_features()));
  Eigen::MatrixXd z(num_groups(), features.cols());
  for (Eigen::Index t = 0; t < features.cols(); ++t) {
    for (int g = 0; g < num_groups(); ++g) {
      z(g, t) = (features(active[g], t) - mean[g]) / std[g];
    }
  }
  return z;
}

Eigen::MatrixXd FeatureNormalization::Denormalize(
    const Eigen::Ref<const Eigen::MatrixXd>& normalized) const {
  FORESIGHT_THROW_UNLESS(normalized.rows() == num_groups(),
                         "normalized has " + std::to_string(normalized.rows()) +
                             " rows, expected " + std::to_string(num_groups()));
  Eigen::MatrixXd features = feature_mean.replicate(1, normalized.cols());
  for (Eigen::Index t = 0; t < normalized.cols(); ++t) {
    for (int g = 0; g < num_groups(); ++g) {
      features(active[g], t) = mean[g] + std[g] * normalized(g, t);
    }
  }
  return features;
}

bool FeatureNormalization::IsValid(std::string* error) const {
  std::string e;
  const int d = num_features();
  if (d != NumFeatures(representation)) {
    e = "FeatureNormalization::feature_mean has " + std::to_string(d) + " entries, expected " +
        std::to_string(NumFeatures(representation));
  } else if (mean.size() != num_groups() || std.size() != num_groups()) {
    e = "FeatureNormalization: mean and std must have one entry per active feature";
  } else {
    for (int g = 0; g < num_groups() && e.empty(); ++g) {
      if (active[g] < 0 || active[g] >= d || (g > 0 && active[g] <= active[g - 1])) {
        e = "FeatureNormalization::active[" + std::to_string(g) +
            "] = " + std::to_string(active[g]) + "; must be ascending in [0, " + std::to_string(d) +
            ")";
      } else if (!(std[g] > 0.0) || !std::isfinite(std[g]) || !std::isfinite(mean[g])) {
        e = "FeatureNormalization::std[" + std::to_string(g) + "] = " + std::to_string(std[g]) +
            "; must be finite and > 0";
      }
    }
  }
  if (error != nullptr) *error = e;
  return e.empty();
}

FeatureMoments::FeatureMoments(Representation rep)
    : representation(rep),
      mean(Eigen::VectorXd::Zero(NumFeatures(rep))),
      m2(Eigen::VectorXd::Zero(NumFeatures(rep))) {}

void FeatureMoments::AddFeatures(const Eigen::Ref<const Eigen::MatrixXd>& features) {
  FORESIGHT_THROW_UNLESS(features.rows() == mean.size(),
                         "features has " + std::to_string(features.rows()) + " rows, expected " +
                             std::to_string(mean.size()));
  if (features.cols() == 0) return;
  FeatureMoments batch(representation);
  batch.count = static_cast<double>(features.cols());
  batch.mean = features.rowwise().mean();
  batch.m2 = (features.colwise() - batch.mean).rowwise().squaredNorm();
  Merge(batch);
}

void FeatureMoments::AddMotions(const MotionSet& set) {
  for (const Motion& m : set.motions) AddFeatures(EncodeFeatures(representation, m.values));
}

void FeatureMoments::Merge(const FeatureMoments& other) {
  FORESIGHT_THROW_UNLESS(other.representation == representation,
                         "cannot merge " + RepresentationToString(other.representation) +
                             " moments into " + RepresentationToString(representation));
  if (other.count == 0.0) return;
  const double total = count + other.count;
  const Eigen::VectorXd delta = other.mean - mean;
  mean += delta * (other.count / total);
  m2 += other.m2 + delta.cwiseProduct(delta) * (count * other.count / total);
  count = total;
}

FeatureNormalization CalcFeatureNormalization(const FeatureMoments& moments,
                                              const FeatureNormalizationOptions& options) {
  ThrowUnlessValid(options);
  FORESIGHT_THROW_UNLESS(moments.count > 0.0, "no training frames");
  const Eigen::VectorXd std_all = (moments.m2 / moments.count).cwiseSqrt();  // ddof 0
  FeatureNormalization norm;
  norm.representation = moments.representation;
  norm.feature_mean = moments.mean;
  for (int i = 0; i < std_all.size(); ++i) {
    if (std_all[i] > options.zero_variance_threshold) norm.active.push_back(i);
  }
  norm.mean.resize(norm.num_groups());
  norm.std.resize(norm.num_groups());
  for (int g = 0; g < norm.num_groups(); ++g) {
    norm.mean[g] = moments.mean[norm.active[g]];
    norm.std[g] = std_all[norm.active[g]];
  }
  return norm;
}

FeatureNormalization CalcFeatureNormalization(Representation rep, const MotionSet& training_set,
                                              const FeatureNormalizationOptions& options) {
  ThrowUnlessValid(options);
  FORESIGHT_THROW_UNLESS(training_set.num_frames() > 0, "the training set has no frames");
  FeatureMoments moments(rep);
  moments.AddMotions(training_set);
  return CalcFeatureNormalization(moments, options);
}

// ---------------------------------------------------------------------------------------------
// Training series

TrainingSeries BuildTrainingSeries(const MotionSet& training_set, const FeatureNormalization& norm,
                                   const WindowOptions& window) {
  ThrowUnlessValid(window);
  ThrowUnlessValid(norm);
  TrainingSeries series;
  series.window = window;
  series.sequence_offset.push_back(0);
  for (const Motion& m : training_set.motions) {
    series.ids.push_back(m.id);
    series.sequence_offset.push_back(series.sequence_offset.back() + m.num_frames());
  }
  series.values.resize(series.sequence_offset.back(), norm.num_groups());
  for (int s = 0; s < training_set.num_sequences(); ++s) {
    const Motion& m = training_set.motions[s];
    const long offset = series.sequence_offset[s];
    const Eigen::MatrixXd z = norm.Normalize(EncodeFeatures(norm.representation, m.values));
    series.values.middleRows(offset, m.num_frames()) = z.transpose();
    for (int start : WindowStarts(m.num_frames(), window)) {
      series.window_starts.push_back(offset + start);
    }
  }
  return series;
}

// ---------------------------------------------------------------------------------------------
// Test windows

TestWindowSelection SelectP1TestWindows(const MotionSet& test_set, const WindowOptions& window) {
  ThrowUnlessValid(window);
  TestWindowSelection selection;
  selection.window = window;
  for (int i = 0; i < test_set.num_sequences(); ++i) {
    const Motion& m = test_set.motions[i];
    const std::vector<int> starts = WindowStarts(m.num_frames(), window);
    for (int s : starts) {
      selection.ids.push_back(m.id);
      selection.windows.push_back(WindowRef{i, s});
    }
    if (!starts.empty() && std::find(selection.actions.begin(), selection.actions.end(),
                                     m.id.action) == selection.actions.end()) {
      selection.actions.push_back(m.id.action);
    }
  }
  std::sort(selection.actions.begin(), selection.actions.end());
  for (const std::string& action : ArchiveActions()) {
    if (std::find(selection.actions.begin(), selection.actions.end(), action) ==
        selection.actions.end()) {
      selection.skipped_actions.emplace_back(action, "no test sequence long enough or present");
    }
  }
  return selection;
}

int64_t LegacyNumpyRandomState::RandInt(int64_t low, int64_t high) {
  FORESIGHT_THROW_UNLESS(high > low, "randint(" + std::to_string(low) + ", " +
                                         std::to_string(high) + "): high must exceed low");
  const uint64_t rng = static_cast<uint64_t>(high - low - 1);
  FORESIGHT_THROW_UNLESS(rng <= 0xFFFFFFFFull, "only 32-bit ranges are ported");
  if (rng == 0) return low;
  uint32_t mask = static_cast<uint32_t>(rng);
  mask |= mask >> 1;
  mask |= mask >> 2;
  mask |= mask >> 4;
  mask |= mask >> 8;
  mask |= mask >> 16;
  uint32_t v;
  do {
    v = NextUint32() & mask;
  } while (v > rng);
  return low + static_cast<int64_t>(v);
}

bool P2SelectionOptions::IsValid(std::string* error) const {
  std::string e;
  if (num_input_frames <= 0 || num_input_frames > 50) {
    e = FieldError("P2SelectionOptions", "num_input_frames", num_input_frames,
                   "must be in [1, 50]");
  } else if (num_output_frames <= 0 || num_output_frames > 100) {
    e = FieldError("P2SelectionOptions", "num_output_frames", num_output_frames,
                   "must be in [1, 100]");
  } else if (draws_per_subaction <= 0) {
    e = FieldError("P2SelectionOptions", "draws_per_subaction", draws_per_subaction, "must be > 0");
  }
  if (error != nullptr) *error = e;
  return e.empty();
}

namespace {
constexpr int kP2DrawLow = 16;          // randint(16, T - 150)
constexpr int kP2DrawHighMargin = 150;  // the draw leaves room for 50 inputs and 100 outputs
}  // namespace

std::vector<std::pair<int, int>> DrawP2StartFrames(int num_frames_1, int num_frames_2,
                                                   const P2SelectionOptions& options) {
  ThrowUnlessValid(options);
  FORESIGHT_THROW_UNLESS(num_frames_1 - kP2DrawHighMargin > kP2DrawLow &&
                             num_frames_2 - kP2DrawHighMargin > kP2DrawLow,
                         "T1 = " + std::to_string(num_frames_1) +
                             ", T2 = " + std::to_string(num_frames_2) + "; both must exceed 166");
  LegacyNumpyRandomState rng(options.seed);
  std::vector<std::pair<int, int>> draws;
  draws.reserve(2 * options.draws_per_subaction);
  for (int i = 0; i < options.draws_per_subaction; ++i) {
    draws.emplace_back(1,
                       static_cast<int>(rng.RandInt(kP2DrawLow, num_frames_1 - kP2DrawHighMargin)));
    draws.emplace_back(2,
                       static_cast<int>(rng.RandInt(kP2DrawLow, num_frames_2 - kP2DrawHighMargin)));
  }
  return draws;
}

TestWindowSelection SelectP2TestWindows(const MotionSet& test_set,
                                        const P2SelectionOptions& options) {
  ThrowUnlessValid(options);
  const std::string& subject = TestSubjects(Protocol::kP2)[0];
  TestWindowSelection selection;
  selection.window = WindowOptions{options.num_input_frames, options.num_output_frames, 1, true};
  for (const std::string& action : ArchiveActions()) {
    const SequenceId id1{subject, action, 1};
    const SequenceId id2{subject, action, 2};
    const int i1 = test_set.Find(id1);
    const int i2 = test_set.Find(id2);
    if (i1 < 0 || i2 < 0) {
      std::string reason;
      if (i1 < 0) reason = id1.ToString();
      if (i2 < 0) reason += (reason.empty() ? "" : " and ") + id2.ToString();
      selection.skipped_actions.emplace_back(action, reason + " missing");
      continue;
    }
    const int t1 = test_set.motions[i1].num_frames();
    const int t2 = test_set.motions[i2].num_frames();
    if (t1 - kP2DrawHighMargin <= kP2DrawLow || t2 - kP2DrawHighMargin <= kP2DrawLow) {
      selection.skipped_actions.emplace_back(action, "a subaction has fewer than 167 frames");
      continue;
    }
    for (const auto& [sub, draw] : DrawP2StartFrames(t1, t2, options)) {
      const int start = draw + 50 - options.num_input_frames;
      selection.ids.push_back(sub == 1 ? id1 : id2);
      selection.windows.push_back(WindowRef{sub == 1 ? i1 : i2, start});
    }
    selection.actions.push_back(action);
  }
  return selection;
}

TestWindowData BuildTestWindows(const MotionSet& test_set, const TestWindowSelection& selection,
                                const FeatureNormalization& norm) {
  ThrowUnlessValid(norm);
  const int h = selection.window.num_input_frames;
  const int f = selection.window.num_output_frames;
  const int num_windows = selection.num_windows();
  TestWindowData data;
  data.window = selection.window;
  data.ids = selection.ids;
  data.windows = selection.windows;
  data.input.assign(norm.num_groups(), Eigen::MatrixXd(h, num_windows));
  data.target.assign(norm.num_groups(), Eigen::MatrixXd(f, num_windows));
  std::map<int, Eigen::MatrixXd> normalized;  // (G x T) of each sequence used, made once
  for (int w = 0; w < num_windows; ++w) {
    const WindowRef& ref = selection.windows[w];
    FORESIGHT_THROW_UNLESS(ref.sequence >= 0 && ref.sequence < test_set.num_sequences(),
                           "window " + std::to_string(w) + " is not from this MotionSet");
    const Motion& m = test_set.motions[ref.sequence];
    FORESIGHT_THROW_UNLESS(ref.start >= 0 && ref.start + h + f <= m.num_frames(),
                           "window " + std::to_string(w) + " does not fit " + m.id.ToString());
    auto it = normalized.find(ref.sequence);
    if (it == normalized.end()) {
      it = normalized
               .emplace(ref.sequence, norm.Normalize(EncodeFeatures(norm.representation, m.values)))
               .first;
    }
    const Eigen::MatrixXd& z = it->second;
    for (int g = 0; g < norm.num_groups(); ++g) {
      data.input[g].col(w) = z.row(g).segment(ref.start, h).transpose();
      data.target[g].col(w) = z.row(g).segment(ref.start + h, f).transpose();
    }
  }
  return data;
}

Eigen::MatrixXd TrueFutureValues(const MotionSet& motion_set, const WindowRef& window,
                                 const WindowOptions& shape) {
  FORESIGHT_THROW_UNLESS(window.sequence >= 0 && window.sequence < motion_set.num_sequences());
  const Motion& m = motion_set.motions[window.sequence];
  FORESIGHT_THROW_UNLESS(window.start >= 0 && window.start + shape.length() <= m.num_frames(),
                         "the window does not fit " + m.id.ToString());
  return m.values.middleCols(window.start + shape.num_input_frames, shape.num_output_frames);
}

}  // namespace foresight
