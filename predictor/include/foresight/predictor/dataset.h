// Datasets for training and evaluating the predictor on the Human3.6M archive (evaluation.md
// sections 1, 5 and 6): the subject splits of the two protocols, loading at 25 Hz, per-joint
// rotation features, zero-variance pruning and normalisation, sliding windows, and the test-window
// selections of both protocols.
//
// Vocabulary.
//  - A *sequence* is one recording (SequenceId), loaded as a Motion: archive values (99 x T), one
//    column per frame, usually downsampled to 25 Hz (frames 0, 2, 4, ... of the 50 Hz file).
//  - A *feature vector* (D = 31 d values, d = RepresentationSize(rep)) encodes the local rotations
//    R_PJ of joints J = 1..31 in one Representation; feature (J - 1) d + k is component k of
//    joint J. The root (J = 0) is dropped: its archive values are per-frame increments.
//  - A *group* g is one active (non-constant) feature, active[g]: one GP each. 6D on the P1
//    training subjects gives G = 96 groups. Normalised value z = (feature - mean[g]) / std[g].
//  - A *window* of a sequence starts at 25 Hz frame s: H input frames s .. s+H-1, then F output
//    (target) frames s+H .. s+H+F-1. Windows never cross sequences.
//
// Typical use (training, then evaluating P1):
//   const auto root = ResolveDataRoot(flag);
//   const MotionSet train = LoadMotions(root, TrainingSubjects(Protocol::kP1));
//   const FeatureNormalization norm = CalcFeatureNormalization(Representation::kSixD, train);
//   const WindowOptions window = DefaultWindowOptions(Protocol::kP1);  // H 12, F 50, stride 1
//   // 142 763 windows on this copy
//   const TrainingSeries series = BuildTrainingSeries(train, norm, window);
//   // group g, window n: x = series.values.col(g).segment(series.window_starts[n], H), y next F
//   const MotionSet test = LoadMotions(root, TestSubjects(Protocol::kP1));
//   const TestWindowSelection selection = SelectP1TestWindows(test);   // 2137 on this copy
//   const TestWindowData data = BuildTestWindows(test, selection, norm);
//   // data.input[g] (H x W); positions of the truth: TrueFutureValues + CalcJointPositions...
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <random>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/rotation.h"
#include "foresight/predictor/skeleton.h"

namespace foresight {

// ---------------------------------------------------------------------------------------------
// Protocols and splits (evaluation.md 6.1 and 6.2)

/// P1: probabilistic metrics (train S1 S5 S6 S7 S8, test S9 S11, H 12, F 50, test stride 25).
/// P2: deterministic MAE (train S1 S6 S7 S8 S9 S11, test S5, H 50, F 25, 256 windows/action).
enum class Protocol { kP1, kP2 };
/// "p1", "p2".
std::string ProtocolToString(Protocol protocol);
/// Inverse of ProtocolToString (also accepts "P1", "P2"). @throws InputError naming the values.
Protocol StringToProtocol(std::string_view name);

/// The training subjects of a protocol, in the order given above.
const std::vector<std::string>& TrainingSubjects(Protocol protocol);
/// The test subjects of a protocol: {"S9", "S11"} for P1, {"S5"} for P2.
const std::vector<std::string>& TestSubjects(Protocol protocol);

/// The 25 Hz frame rate every protocol uses.
inline constexpr double kProtocolFps = 25.0;

// ---------------------------------------------------------------------------------------------
// Windows

/// The shape of windows and the step between the starts of consecutive ones.
struct WindowOptions {
  int num_input_frames = 12;   ///< H
  int num_output_frames = 50;  ///< F
  int stride = 1;              ///< s = 0, stride, 2 stride, ...
  /// True: s < T - H - F, the bound of the test windows (evaluation.md 6.1; MO and DLow's
  /// range(0, T - H - F, stride)). False: s <= T - H - F, every window that fits; the reference
  /// run trained on these (142 763 P1 training windows, gp_p1_group.json "training").
  bool strict_bound = true;
  int length() const { return num_input_frames + num_output_frames; }
  /// False with *error like "WindowOptions::stride = 0; must be > 0".
  bool IsValid(std::string* error) const;
};
/// Training windows of a protocol, every one that fits: P1 (H 12, F 50, stride 1), P2 (H 50,
/// F 25, stride 1), both with strict_bound = false.
WindowOptions DefaultWindowOptions(Protocol protocol);

/// Window starts of a T-frame sequence: s = 0, stride, 2 stride, ... while s < T - H - F (or
/// s <= T - H - F without strict_bound). @throws std::invalid_argument if !options.IsValid().
std::vector<int> WindowStarts(int num_frames, const WindowOptions& options);
/// WindowStarts(num_frames, options).size(), without the vector.
int CountWindows(int num_frames, const WindowOptions& options);

// ---------------------------------------------------------------------------------------------
// Loading

/// Keeps the even frames 0, 2, 4, ... of values (rows x T): rows x ceil(T / 2).
Eigen::MatrixXd DownsampleEvenFrames(const Eigen::Ref<const Eigen::MatrixXd>& values);
/// A 50 Hz Motion at 25 Hz (fps halved, even frames). @pre motion.fps == 50.
Motion DownsampleTo25Hz(const Motion& motion);

/// True for the recording every protocol leaves out: S11 directions_2 (evaluation.md 6.1).
bool IsExcludedSequence(const SequenceId& id);

/// Every sequence of the subjects in canonical order: subjects as listed, then the 15 actions
/// in alphabetical order, then subaction 1 and 2 (30 per subject; excluded ones included).
std::vector<SequenceId> CanonicalSequenceIds(std::span<const std::string> subjects);

struct LoadOptions {
  bool downsample_to_25hz = true;  ///< keep even frames (evaluation.md 6); false keeps 50 Hz
  bool skip_excluded = true;       ///< leave out S11 directions_2 (IsExcludedSequence)
  int num_threads = 2;             ///< files read in parallel (each file is one task)
  bool IsValid(std::string* error) const;
};

/// The sequences of a list of subjects, in canonical order. Files that are absent are listed,
/// not an error: this copy of the archive lacks 26 of 210 (evaluation.md 1).
struct MotionSet {
  std::vector<Motion> motions;       ///< (S) the sequences present, canonical order
  std::vector<int> file_num_frames;  ///< (S) frames in each file (50 Hz), before downsampling
  std::vector<SequenceId> missing;   ///< sequences whose file is absent, canonical order
  std::vector<SequenceId> excluded;  ///< sequences left out on purpose (S11 directions_2)

  int num_sequences() const { return static_cast<int>(motions.size()); }
  /// Sum of num_frames() over motions.
  long num_frames() const;
  /// Index into motions of id, or -1 if it is not loaded.
  int Find(const SequenceId& id) const;
};

/// Loads every sequence of the subjects (CanonicalSequenceIds order) from root.
/// @throws InputError if root/dataset or a subject's folder is missing, or a present file is
/// bad (naming the file and line). Missing files are recorded in MotionSet::missing.
MotionSet LoadMotions(const std::filesystem::path& root, std::span<const std::string> subjects,
                      const LoadOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Rotation features

/// Features per frame: 31 * RepresentationSize(rep) (93, 124 or 186).
int NumFeatures(Representation rep);
/// Index of component k of joint J (1..31) in a feature vector: (J - 1) d + k.
int FeatureIndex(Representation rep, int joint, int component);

/// Encodes archive frames values (99 x T) as features (D x T). Expmap features are the archive's
/// own values (no round trip through a matrix, so exact zeros stay exact); quaternion features
/// are (w, x, y, z) = ExpmapToQuaternion(r_PJ), w >= 0; 6D features are RotationToSixD of
/// ExpmapToRotation(r_PJ), MA's matrix, as in the reference pipeline.
/// @throws std::invalid_argument if values.rows() != 99.
Eigen::MatrixXd EncodeFeatures(Representation rep, const Eigen::Ref<const Eigen::MatrixXd>& values);

/// The 32 local rotations R_PJ of one feature vector (D): the root and the static joints
/// (StaticJoints()) are the identity, the others DecodeRotation of their d values.
/// @throws std::invalid_argument if features.size() != NumFeatures(rep).
std::vector<Eigen::Matrix3d> DecodeJointRotations(
    Representation rep, const Eigen::Ref<const Eigen::VectorXd>& features);

/// p_HJ (3 x 32) [m] of one feature vector (DecodeJointRotations, then CalcForwardKinematics
/// with the root rotation identity). Reuses data as workspace; the result is also in data->p_HJ.
const Eigen::Matrix3Xd& CalcJointPositionsFromFeatures(
    const Skeleton& skeleton, Representation rep, const Eigen::Ref<const Eigen::VectorXd>& features,
    KinematicsData* data);

// ---------------------------------------------------------------------------------------------
// Zero-variance pruning and normalisation (evaluation.md 5)

struct FeatureNormalizationOptions {
  /// A feature is active iff its population std over the training frames is > this (HT
  /// dims.compute_dynamic_dims).
  double zero_variance_threshold = 1e-4;
  bool IsValid(std::string* error) const;
};

/// Which features are modelled (one group each) and how they are normalised; everything needed
/// to go from features to normalised group values and back. Plain data: a model file stores it.
struct FeatureNormalization {
  Representation representation = Representation::kSixD;
  std::vector<int> active;       ///< (G) feature index of group g, ascending
  Eigen::VectorXd mean;          ///< (G) mean of group g over the training frames
  Eigen::VectorXd std;           ///< (G) population std (ddof 0) of group g, > threshold
  Eigen::VectorXd feature_mean;  ///< (D) mean of every feature; pruned ones are refilled with it

  int num_groups() const { return static_cast<int>(active.size()); }
  int num_features() const { return static_cast<int>(feature_mean.size()); }

  /// Normalised group values (G x T) of features (D x T): z = (f[active[g]] - mean) / std.
  /// @throws std::invalid_argument if features.rows() != num_features().
  Eigen::MatrixXd Normalize(const Eigen::Ref<const Eigen::MatrixXd>& features) const;
  /// Inverse of Normalize: features (D x T) from z (G x T), pruned features set to feature_mean.
  /// @throws std::invalid_argument if normalized.rows() != num_groups().
  Eigen::MatrixXd Denormalize(const Eigen::Ref<const Eigen::MatrixXd>& normalized) const;
  /// Consistent sizes, active ascending and in range, std > 0.
  bool IsValid(std::string* error) const;
};

/// Mean and sum of squared deviations of every feature over the frames added so far. Exact
/// two-pass sums per batch of frames, merged with Chan et al.'s pairwise update: statistics
/// over many sequences (or subjects) need one batch in memory at a time, and merging the
/// moments of two sets gives the moments of their union.
struct FeatureMoments {
  explicit FeatureMoments(Representation rep = Representation::kSixD);
  Representation representation;
  double count = 0.0;    ///< frames added
  Eigen::VectorXd mean;  ///< (D)
  Eigen::VectorXd m2;    ///< (D) sum over frames of (feature - mean)^2

  /// Adds frames of features (D x T). @throws std::invalid_argument if rows != D.
  void AddFeatures(const Eigen::Ref<const Eigen::MatrixXd>& features);
  /// Adds every frame of every sequence of set (EncodeFeatures of each).
  void AddMotions(const MotionSet& set);
  /// Adds other's frames. @throws std::invalid_argument if the representations differ.
  void Merge(const FeatureMoments& other);
};

/// The active features (population std = sqrt(m2 / count) > threshold) with their mean and std;
/// feature_mean is the mean of every feature. @throws std::invalid_argument if count == 0.
FeatureNormalization CalcFeatureNormalization(const FeatureMoments& moments,
                                              const FeatureNormalizationOptions& options = {});

/// CalcFeatureNormalization of the moments of all frames of all sequences of training_set (at
/// its frame rate; 25 Hz for the protocols). 6D on the P1 training subjects: 96 groups.
/// @throws std::invalid_argument if training_set has no frames or options are invalid.
FeatureNormalization CalcFeatureNormalization(Representation rep, const MotionSet& training_set,
                                              const FeatureNormalizationOptions& options = {});

// ---------------------------------------------------------------------------------------------
// Training data for the GP trainer

/// The normalised series of every group over all training sequences, concatenated, and the
/// windows inside them. Group g, window n: inputs values.col(g).segment(window_starts[n], H),
/// targets values.col(g).segment(window_starts[n] + H, F).
struct TrainingSeries {
  WindowOptions window;         ///< H, F and the stride used for window_starts
  std::vector<SequenceId> ids;  ///< (S) the sequences, canonical order
  std::vector<long>
      sequence_offset;              ///< (S + 1) row of each sequence's first frame; last = T_total
  Eigen::MatrixXd values;           ///< (T_total x G) normalised values; column g contiguous
  std::vector<long> window_starts;  ///< (N) row of each window's first input frame, ascending

  int num_groups() const { return static_cast<int>(values.cols()); }
  long num_windows() const { return static_cast<long>(window_starts.size()); }
};

/// Encodes, normalises and concatenates the sequences of training_set; windows per sequence as
/// WindowStarts(T, window). @throws std::invalid_argument if window or norm is invalid.
TrainingSeries BuildTrainingSeries(const MotionSet& training_set, const FeatureNormalization& norm,
                                   const WindowOptions& window);

// ---------------------------------------------------------------------------------------------
// Test-window selections

/// One window: sequence index into the MotionSet it was selected from, and its 25 Hz start s
/// (inputs s .. s+H-1, targets s+H .. s+H+F-1).
struct WindowRef {
  int sequence = -1;
  int start = 0;
};

/// The test windows of one protocol, in evaluation order, and what could not be evaluated.
struct TestWindowSelection {
  WindowOptions window;              ///< H, F (and the P1 stride)
  std::vector<SequenceId> ids;       ///< (W) the sequence of each window
  std::vector<WindowRef> windows;    ///< (W)
  std::vector<std::string> actions;  ///< actions with at least one window, alphabetical
  /// Actions that could not be evaluated, each with the reason ("S5/waiting_1 missing").
  std::vector<std::pair<std::string, std::string>> skipped_actions;

  int num_windows() const { return static_cast<int>(windows.size()); }
};

/// P1 (evaluation.md 6.1): for each sequence of test_set in order, windows at
/// WindowStarts(T25, window). The default (H 12, F 50, stride 25, strict) gives 2137 windows on
/// this copy.
TestWindowSelection SelectP1TestWindows(const MotionSet& test_set,
                                        const WindowOptions& window = {12, 50, 25, true});

/// NumPy's legacy RandomState (MT19937, init_genrand seeding) and its randint, bit for bit.
class LegacyNumpyRandomState {
 public:
  explicit LegacyNumpyRandomState(uint32_t seed) : engine_(seed) {}
  /// One 32-bit MT19937 output.
  uint32_t NextUint32() { return static_cast<uint32_t>(engine_()); }
  /// randint(low, high): uniform in [low, high), by masked rejection (evaluation.md 6.2).
  /// @pre high > low and high - low - 1 < 2^32.
  int64_t RandInt(int64_t low, int64_t high);

 private:
  std::mt19937 engine_;
};

struct P2SelectionOptions {
  int num_input_frames = 50;      ///< H (the window starts at draw + 50 - H)
  int num_output_frames = 25;     ///< F
  int draws_per_subaction = 128;  ///< 128 pairs: 256 windows per action
  uint32_t seed = 1234567890;     ///< a fresh generator per action
  bool IsValid(std::string* error) const;
};

/// The (subaction, draw) pairs of one action: 128 times s1 = randint(16, T1 - 150) then
/// s2 = randint(16, T2 - 150), in order (1, s1), (2, s2), ... T1, T2 are the 25 Hz lengths.
/// Walking on this copy (T1 1500, T2 1261) starts (1,1087), (2,955), (1,1145), (2,332), ...
/// @pre T1, T2 > 166.
std::vector<std::pair<int, int>> DrawP2StartFrames(int num_frames_1, int num_frames_2,
                                                   const P2SelectionOptions& options = {});

/// P2 (evaluation.md 6.2): for each of the 15 actions in alphabetical order whose two S5
/// subactions are both in test_set, the windows of DrawP2StartFrames (start = draw + 50 - H).
/// Actions lacking a subaction are in skipped_actions. On this copy: 11 actions, 2816 windows.
TestWindowSelection SelectP2TestWindows(const MotionSet& test_set,
                                        const P2SelectionOptions& options = {});

/// The test windows in the GP's form: per group, the normalised inputs and true targets of all
/// windows as columns.
struct TestWindowData {
  WindowOptions window;                 ///< H, F
  std::vector<SequenceId> ids;          ///< (W)
  std::vector<WindowRef> windows;       ///< (W) into the MotionSet the data was built from
  std::vector<Eigen::MatrixXd> input;   ///< (G) x (H x W): column w = window w, oldest frame first
  std::vector<Eigen::MatrixXd> target;  ///< (G) x (F x W): the true normalised future

  int num_windows() const { return static_cast<int>(windows.size()); }
};

/// Builds input and target of every window of selection (made from test_set).
TestWindowData BuildTestWindows(const MotionSet& test_set, const TestWindowSelection& selection,
                                const FeatureNormalization& norm);

/// The archive values (99 x F) of a window's true future frames (the ground truth for FK and
/// Euler-angle metrics). @pre the window was selected from motion_set with this window shape.
Eigen::MatrixXd TrueFutureValues(const MotionSet& motion_set, const WindowRef& window,
                                 const WindowOptions& shape);

}  // namespace foresight
