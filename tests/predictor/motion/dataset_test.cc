// Tests predictor/src/motion/dataset.cc: downsampling, windows and their strict bound, loading
// in canonical order, the P1 and P2 test-window selections on the real data, the NumPy RNG
// port, features, zero-variance pruning (96 6D dims), normalisation and its inverse, against
// evaluation.md and the shared fixture gp_p1_group.json.
#include "foresight/predictor/dataset.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "common/asan.h"
#include "common/test_util.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"

namespace foresight {
namespace {

using testing::CompareMatrices;
using testing::DataRoot;
using ::testing::ElementsAre;
using ::testing::HasSubstr;
using ::testing::Pair;

// The P1 test subjects (S9, S11) and S5, loaded once per process: small enough for every test.
const MotionSet& P1Test() {
  static const MotionSet set = LoadMotions(DataRoot(), TestSubjects(Protocol::kP1));
  return set;
}
// Four real sequences at 25 Hz (S9 walking 1 and 2, S9 posing 1, S11 eating 1): for tests of
// properties that do not need whole subjects.
const MotionSet& SmallSet() {
  static const MotionSet set = [] {
    MotionSet s;
    for (const SequenceId& id : std::vector<SequenceId>{{"S9", "walking", 1},
                                                        {"S9", "walking", 2},
                                                        {"S9", "posing", 1},
                                                        {"S11", "eating", 1}}) {
      s.motions.push_back(DownsampleTo25Hz(ReadMotion(DataRoot(), id)));
      s.file_num_frames.push_back(2 * s.motions.back().num_frames());
    }
    return s;
  }();
  return set;
}

// Tests that need all of P1's training subjects are left out of sanitizer builds (they take
// minutes there); the same code runs under the sanitizers on SmallSet().
#if defined(FORESIGHT_TEST_ASAN)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif

const MotionSet& P2Test() {
  static const MotionSet set = LoadMotions(DataRoot(), TestSubjects(Protocol::kP2));
  return set;
}

TEST(DatasetTest, SplitsAndProtocols) {
  EXPECT_THAT(TrainingSubjects(Protocol::kP1), ElementsAre("S1", "S5", "S6", "S7", "S8"));
  EXPECT_THAT(TestSubjects(Protocol::kP1), ElementsAre("S9", "S11"));
  EXPECT_THAT(TrainingSubjects(Protocol::kP2), ElementsAre("S1", "S6", "S7", "S8", "S9", "S11"));
  EXPECT_THAT(TestSubjects(Protocol::kP2), ElementsAre("S5"));
  EXPECT_EQ(StringToProtocol(ProtocolToString(Protocol::kP2)), Protocol::kP2);
  EXPECT_THROW(StringToProtocol("p3"), InputError);
  EXPECT_EQ(DefaultWindowOptions(Protocol::kP1).length(), 62);
  EXPECT_EQ(DefaultWindowOptions(Protocol::kP2).length(), 75);
}

TEST(DatasetTest, DownsampleKeepsEvenFrames) {
  Eigen::MatrixXd v(2, 5);
  v << 0, 1, 2, 3, 4, 10, 11, 12, 13, 14;
  const Eigen::MatrixXd d = DownsampleEvenFrames(v);
  Eigen::MatrixXd expected(2, 3);
  expected << 0, 2, 4, 10, 12, 14;
  EXPECT_TRUE(CompareMatrices(d, expected, 0.0));
  EXPECT_EQ(DownsampleEvenFrames(v.leftCols(4)).cols(), 2);  // ceil(T / 2)
  Motion m;
  m.values = v;
  EXPECT_EQ(DownsampleTo25Hz(m).fps, 25.0);
  EXPECT_THROW(DownsampleTo25Hz(DownsampleTo25Hz(m)), std::invalid_argument);
}

TEST(DatasetTest, WindowStartsStrictBound) {
  const WindowOptions w{12, 50, 25};
  EXPECT_TRUE(WindowStarts(62, w).empty());  // s = 0 needs 0 < T - 62
  EXPECT_THAT(WindowStarts(63, w), ElementsAre(0));
  EXPECT_THAT(WindowStarts(87, w), ElementsAre(0));  // 25 < 25 fails
  EXPECT_THAT(WindowStarts(88, w), ElementsAre(0, 25));
  EXPECT_EQ(CountWindows(1000, w), 38);  // s = 0 .. 925 < 938
  for (int t = 0; t < 300; ++t) {
    for (int stride : {1, 3, 25}) {
      const WindowOptions o{5, 7, stride};
      int brute = 0;
      for (int s = 0; s < t - 12; s += stride) ++brute;
      EXPECT_EQ(CountWindows(t, o), brute) << t << " " << stride;
    }
  }
  // Without the strict bound every window that fits: s + H + F <= T.
  EXPECT_THAT(WindowStarts(62, {12, 50, 25, false}), ElementsAre(0));
  EXPECT_THAT(WindowStarts(87, {12, 50, 25, false}), ElementsAre(0, 25));
  EXPECT_EQ(CountWindows(100, DefaultWindowOptions(Protocol::kP1)), 39);  // s = 0 .. 38
  EXPECT_EQ(CountWindows(100, DefaultWindowOptions(Protocol::kP2)), 26);
  std::string error;
  EXPECT_FALSE((WindowOptions{12, 50, 0}).IsValid(&error));
  EXPECT_EQ(error, "WindowOptions::stride = 0; must be > 0");
  EXPECT_THROW(WindowStarts(100, {0, 50, 1}), std::invalid_argument);
}

TEST(DatasetTest, CanonicalOrder) {
  const std::vector<std::string> subjects = {"S11", "S9"};
  const std::vector<SequenceId> ids = CanonicalSequenceIds(subjects);
  ASSERT_EQ(ids.size(), 60u);
  EXPECT_EQ(ids[0].ToString(), "S11/directions_1");
  EXPECT_EQ(ids[1].ToString(), "S11/directions_2");
  EXPECT_EQ(ids[2].ToString(), "S11/discussion_1");
  EXPECT_EQ(ids[29].ToString(), "S11/walkingtogether_2");
  EXPECT_EQ(ids[30].ToString(), "S9/directions_1");
  EXPECT_TRUE(IsExcludedSequence({"S11", "directions", 2}));
  EXPECT_FALSE(IsExcludedSequence({"S11", "directions", 1}));
  EXPECT_FALSE(IsExcludedSequence({"S9", "directions", 2}));
}

TEST(DatasetTest, LoadsP1TestSubjectsWithMissingAndExcluded) {
  const MotionSet& set = P1Test();
  std::vector<std::string> missing, excluded;
  for (const auto& id : set.missing) missing.push_back(id.ToString());
  for (const auto& id : set.excluded) excluded.push_back(id.ToString());
  EXPECT_THAT(missing, ElementsAre("S9/discussion_1", "S9/discussion_2", "S9/smoking_1",
                                   "S9/smoking_2", "S11/sittingdown_1", "S11/sittingdown_2"));
  EXPECT_THAT(excluded, ElementsAre("S11/directions_2"));
  EXPECT_EQ(set.num_sequences(), 60 - 6 - 1);
  ASSERT_EQ(set.file_num_frames.size(), set.motions.size());
  for (const Motion& m : set.motions) {
    EXPECT_EQ(m.fps, 25.0);
    EXPECT_EQ(m.values.rows(), 99);
  }
  // Canonical order: S9 first, actions alphabetical, subaction 1 then 2.
  EXPECT_EQ(set.motions[0].id.ToString(), "S9/directions_1");
  EXPECT_EQ(set.motions[1].id.ToString(), "S9/directions_2");
  EXPECT_EQ(set.motions.back().id.ToString(), "S11/walkingtogether_2");
  // 25 Hz = the even frames of the 50 Hz file, T25 = ceil(T / 2); threads change nothing.
  const Motion raw = ReadMotion(DataRoot(), {"S9", "walking", 1});
  const int i = set.Find({"S9", "walking", 1});
  ASSERT_GE(i, 0);
  EXPECT_EQ(set.motions[i].num_frames(), (raw.num_frames() + 1) / 2);
  EXPECT_EQ(set.file_num_frames[i], raw.num_frames());
  EXPECT_TRUE(CompareMatrices(set.motions[i].values, DownsampleEvenFrames(raw.values), 0.0));
  const std::vector<std::string> s9 = {"S9"};
  const MotionSet one_thread = LoadMotions(DataRoot(), s9, {.num_threads = 1});
  EXPECT_TRUE(CompareMatrices(one_thread.motions[5].values, set.motions[5].values, 0.0));
  EXPECT_EQ(set.Find({"S9", "smoking", 1}), -1);
}

TEST(DatasetTest, LoadErrorsNameTheFile) {
  const auto root = testing::ScratchDir();
  const std::vector<std::string> s1 = {"S1"};
  EXPECT_THAT([&] { LoadMotions(root, s1); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("no dataset/ folder")));
  std::filesystem::create_directories(root / "dataset");
  EXPECT_THAT([&] { LoadMotions(root, s1); },
              ::testing::ThrowsMessage<InputError>(HasSubstr("dataset/S1: no such folder")));
  // Two bad files: the first in canonical order is reported, whatever the threads do.
  WriteFileAtomically(root / "dataset" / "S1" / "walking_1.txt", "1,2,3\n");
  WriteFileAtomically(root / "dataset" / "S1" / "eating_2.txt", "");
  for (int threads : {1, 2, 4}) {
    EXPECT_THAT([&] { LoadMotions(root, s1, {.num_threads = threads}); },
                ::testing::ThrowsMessage<InputError>(HasSubstr("eating_2.txt: empty file")));
  }
  // A set of good files: all others are recorded as missing.
  WriteFileAtomically(root / "dataset" / "S1" / "eating_2.txt",
                      ReadFile(testing::TestDataDir() / "good.txt"));
  std::filesystem::remove(root / "dataset" / "S1" / "walking_1.txt");
  const MotionSet set = LoadMotions(root, s1);
  ASSERT_EQ(set.num_sequences(), 1);
  EXPECT_EQ(set.motions[0].num_frames(), 2);
  EXPECT_EQ(set.missing.size(), 29u);
}

TEST(DatasetTest, P1TestWindows) {
  const TestWindowSelection sel = SelectP1TestWindows(P1Test());
  EXPECT_EQ(sel.num_windows(), 2137);  // evaluation.md 6.1, this copy
  int s9 = 0;
  for (const auto& id : sel.ids) s9 += id.subject == "S9";
  EXPECT_EQ(s9, 1137);
  EXPECT_EQ(sel.num_windows() - s9, 1000);  // 1077 less the 77 of S11/sittingdown_2
  EXPECT_EQ(sel.actions.size(), 15u);
  EXPECT_TRUE(sel.skipped_actions.empty());
  // The windows the fixture names, by index.
  const auto fixture = testing::LoadJson(testing::FixturesDir() / "gp_p1_group.json");
  for (const auto& w : fixture["test_windows"]) {
    const int index = w["window_index"];
    const SequenceId id{w["subject"], w["action"], w["subaction"]};
    EXPECT_EQ(sel.ids[index], id) << index;
    EXPECT_EQ(sel.windows[index].start, w["start_frame_25hz"].get<int>()) << index;
    EXPECT_EQ(P1Test().motions[sel.windows[index].sequence].id, id);
  }
  // Strictly inside: the last window of each sequence ends before its last frame.
  for (const WindowRef& w : sel.windows) {
    EXPECT_LT(w.start + 62, P1Test().motions[w.sequence].num_frames());
    EXPECT_EQ(w.start % 25, 0);
  }
}

TEST(DatasetTest, NumpyRandomStatePort) {
  // MT19937 seeded by init_genrand: the first outputs for seed 5489 are the reference ones.
  LegacyNumpyRandomState rng(5489);
  EXPECT_EQ(rng.NextUint32(), 3499211612u);
  EXPECT_EQ(rng.NextUint32(), 581869302u);
  // randint(0, 1) draws nothing; the state is untouched.
  LegacyNumpyRandomState a(1), b(1);
  EXPECT_EQ(a.RandInt(3, 4), 3);
  EXPECT_EQ(a.NextUint32(), b.NextUint32());
  // Masked rejection: randint(0, 5) uses mask 7 and rejects 5, 6, 7.
  LegacyNumpyRandomState c(42), d(42);
  for (int i = 0; i < 1000; ++i) {
    uint32_t v;
    do {
      v = d.NextUint32() & 7u;
    } while (v > 4);
    ASSERT_EQ(c.RandInt(0, 5), static_cast<int64_t>(v));
  }
  // The check values of evaluation.md 6.2 (walking, T1 = 1500, T2 = 1261).
  const auto draws = DrawP2StartFrames(1500, 1261);
  ASSERT_EQ(draws.size(), 256u);
  using Draws = std::vector<std::pair<int, int>>;
  EXPECT_THAT(Draws(draws.begin(), draws.begin() + 6),
              ElementsAre(Pair(1, 1087), Pair(2, 955), Pair(1, 1145), Pair(2, 332), Pair(1, 660),
                          Pair(2, 304)));
  for (const auto& [sub, s] : draws) {
    EXPECT_GE(s, 16);
    EXPECT_LT(s, (sub == 1 ? 1500 : 1261) - 150);
  }
}

TEST(DatasetTest, P2TestWindows) {
  const MotionSet& s5 = P2Test();
  const int w1 = s5.Find({"S5", "walking", 1});
  const int w2 = s5.Find({"S5", "walking", 2});
  ASSERT_GE(w1, 0);
  ASSERT_GE(w2, 0);
  EXPECT_EQ(s5.motions[w1].num_frames(), 1500);
  EXPECT_EQ(s5.motions[w2].num_frames(), 1261);
  const TestWindowSelection sel = SelectP2TestWindows(s5);
  EXPECT_EQ(sel.num_windows(), 2816);
  EXPECT_EQ(sel.actions.size(), 11u);
  std::vector<std::string> skipped;
  for (const auto& [action, reason] : sel.skipped_actions) skipped.push_back(action);
  EXPECT_THAT(skipped, ElementsAre("directions", "discussion", "sittingdown", "waiting"));
  EXPECT_EQ(sel.skipped_actions[0].second, "S5/directions_1 missing");
  EXPECT_EQ(sel.skipped_actions[1].second, "S5/discussion_1 and S5/discussion_2 missing");
  // Walking's first windows are the check values (input [s, s+50), target [s+50, s+75)).
  const auto it = std::find(sel.actions.begin(), sel.actions.end(), "walking");
  const int first = 256 * static_cast<int>(it - sel.actions.begin());
  const std::vector<std::pair<int, int>> expected = {{1, 1087}, {2, 955}, {1, 1145},
                                                     {2, 332},  {1, 660}, {2, 304}};
  for (int k = 0; k < 6; ++k) {
    EXPECT_EQ(sel.ids[first + k].action, "walking");
    EXPECT_EQ(sel.ids[first + k].subaction, expected[k].first);
    EXPECT_EQ(sel.windows[first + k].start, expected[k].second);
  }
  EXPECT_EQ(sel.window.num_input_frames, 50);
  EXPECT_EQ(sel.window.num_output_frames, 25);
  // Shorter inputs start later: s + 50 - H.
  P2SelectionOptions h10;
  h10.num_input_frames = 10;
  EXPECT_EQ(SelectP2TestWindows(s5, h10).windows[first].start, 1087 + 40);
}

TEST(DatasetTest, FeatureLayoutAndEncoding) {
  EXPECT_EQ(NumFeatures(Representation::kExpmap), 93);
  EXPECT_EQ(NumFeatures(Representation::kQuaternion), 124);
  EXPECT_EQ(NumFeatures(Representation::kSixD), 186);
  EXPECT_EQ(FeatureIndex(Representation::kSixD, 2, 3), 9);
  EXPECT_EQ(FeatureIndex(Representation::kSixD, 31, 5), 185);
  const Motion& m = SmallSet().motions[0];
  const Eigen::MatrixXd values = m.values.leftCols(20);
  const Eigen::MatrixXd e = EncodeFeatures(Representation::kExpmap, values);
  EXPECT_TRUE(CompareMatrices(e, values.bottomRows(93), 0.0));
  for (Representation rep :
       {Representation::kExpmap, Representation::kQuaternion, Representation::kSixD}) {
    const Eigen::MatrixXd f = EncodeFeatures(rep, values);
    const int d = RepresentationSize(rep);
    for (int t = 0; t < 20; ++t) {
      const std::vector<Eigen::Matrix3d> R = DecodeJointRotations(rep, f.col(t));
      ASSERT_EQ(R.size(), 32u);
      EXPECT_TRUE(CompareMatrices(R[0], Eigen::Matrix3d::Identity(), 0.0));
      for (int j = 1; j < 32; ++j) {
        const Eigen::Matrix3d expected = ExpmapToRotation(values.col(t).segment<3>(3 + 3 * j));
        // Quaternions and 6D re-orthonormalise MA's matrix (orthonormal to ~1e-7).
        EXPECT_TRUE(CompareMatrices(R[j], expected, 2.5e-7)) << j;
        EXPECT_TRUE(
            CompareMatrices(DecodeRotation(rep, f.col(t).data() + (j - 1) * d), expected, 2.5e-7));
      }
      // FK from features equals FK from the archive frame (root identity in both).
      KinematicsData data(H36mSkeleton());
      EXPECT_TRUE(
          CompareMatrices(CalcJointPositionsFromFeatures(H36mSkeleton(), rep, f.col(t), &data),
                          CalcJointPositionsFromArchiveFrame(H36mSkeleton(), values.col(t)), 1e-6));
    }
  }
  EXPECT_THROW(EncodeFeatures(Representation::kSixD, values.topRows(98)), std::invalid_argument);
}

TEST(DatasetTest, NormalizationOnSmallSetByHand) {
  // Two sequences of two frames; only joint 2's x exp-map and joint 5's z vary.
  MotionSet set;
  for (int s = 0; s < 2; ++s) {
    Motion m;
    m.values = Eigen::MatrixXd::Zero(99, 2);
    m.values(3 + 3 * 2, 0) = 0.1 + s;
    m.values(3 + 3 * 2, 1) = 0.3 + s;
    m.values(3 + 3 * 5 + 2, 1) = 5e-5;  // std 2.2e-5 < 1e-4: pruned
    set.motions.push_back(m);
  }
  const FeatureNormalization n = CalcFeatureNormalization(Representation::kExpmap, set);
  ASSERT_THAT(n.active, ElementsAre(3));
  // Values 0.1, 0.3, 1.1, 1.3: mean 0.7, population variance ((0.6^2 + 0.4^2) * 2) / 4 = 0.26.
  EXPECT_NEAR(n.mean[0], 0.7, 1e-15);
  EXPECT_NEAR(n.std[0], std::sqrt(0.26), 1e-15);
  EXPECT_NEAR(n.feature_mean[FeatureIndex(Representation::kExpmap, 5, 2)], 2.5e-5, 1e-20);
  std::string error;
  EXPECT_TRUE(n.IsValid(&error)) << error;
  const Eigen::MatrixXd f = EncodeFeatures(Representation::kExpmap, set.motions[1].values);
  const Eigen::MatrixXd z = n.Normalize(f);
  EXPECT_NEAR(z(0, 0), (1.1 - 0.7) / std::sqrt(0.26), 1e-14);
  const Eigen::MatrixXd back = n.Denormalize(z);
  EXPECT_NEAR(back(3, 1), 1.3, 1e-14);
  EXPECT_EQ(back(FeatureIndex(Representation::kExpmap, 5, 2), 1), 2.5e-5);  // the constant
  EXPECT_THROW(n.Normalize(f.topRows(90)), std::invalid_argument);
  EXPECT_THROW(CalcFeatureNormalization(Representation::kExpmap, MotionSet{}),
               std::invalid_argument);
}

TEST(DatasetTest, FeatureMomentsMergeEqualsWhole) {
  // Moments of two halves merged = moments of all at once = a direct two-pass computation.
  const MotionSet& both = SmallSet();
  MotionSet first, second;
  for (int i = 0; i < both.num_sequences(); ++i) {
    (i < 2 ? first : second).motions.push_back(both.motions[i]);
  }
  for (Representation rep :
       {Representation::kExpmap, Representation::kQuaternion, Representation::kSixD}) {
    FeatureMoments a(rep), b(rep), whole(rep);
    a.AddMotions(first);
    b.AddMotions(second);
    a.Merge(b);
    whole.AddMotions(both);
    EXPECT_EQ(a.count, static_cast<double>(both.num_frames()));
    EXPECT_TRUE(CompareMatrices(a.mean, whole.mean, 1e-13));
    EXPECT_TRUE(CompareMatrices(a.m2, whole.m2, 1e-9 * whole.m2.maxCoeff()));
    Eigen::MatrixXd all(NumFeatures(rep), both.num_frames());
    long t = 0;
    for (const Motion& m : both.motions) {
      all.middleCols(t, m.num_frames()) = EncodeFeatures(rep, m.values);
      t += m.num_frames();
    }
    const Eigen::VectorXd mean = all.rowwise().mean();
    const Eigen::VectorXd m2 = (all.colwise() - mean).rowwise().squaredNorm();
    EXPECT_TRUE(CompareMatrices(whole.mean, mean, 1e-13));
    EXPECT_TRUE(CompareMatrices(whole.m2, m2, 1e-9 * m2.maxCoeff()));
    EXPECT_THROW(a.Merge(FeatureMoments(rep == Representation::kSixD ? Representation::kExpmap
                                                                     : Representation::kSixD)),
                 std::invalid_argument);
  }
}

TEST(DatasetTest, NormalizationRoundTrip) {
  // Normalising and denormalising gives back every active feature, and every pruned one to
  // within its spread, which is below the threshold.
  for (Representation rep :
       {Representation::kExpmap, Representation::kQuaternion, Representation::kSixD}) {
    const FeatureNormalization n = CalcFeatureNormalization(rep, SmallSet());
    std::string error;
    ASSERT_TRUE(n.IsValid(&error)) << error;
    EXPECT_GT(n.num_groups(), 40);
    const Eigen::MatrixXd f = EncodeFeatures(rep, SmallSet().motions[2].values);
    const Eigen::MatrixXd z = n.Normalize(f);
    ASSERT_EQ(z.rows(), n.num_groups());
    const Eigen::MatrixXd back = n.Denormalize(z);
    std::vector<bool> active(n.num_features(), false);
    for (int i : n.active) active[i] = true;
    for (int i = 0; i < n.num_features(); ++i) {
      const double tol = active[i] ? 1e-12 : 5e-4;
      EXPECT_TRUE(CompareMatrices(back.row(i), f.row(i), tol)) << i;
    }
  }
}

TEST(DatasetTest, TrainingSeriesAndTestWindowsOnSmallSet) {
  const MotionSet& set = SmallSet();
  const FeatureNormalization six = CalcFeatureNormalization(Representation::kSixD, set);
  const WindowOptions window{12, 50, 1, false};
  const TrainingSeries series = BuildTrainingSeries(set, six, window);
  ASSERT_EQ(series.values.rows(), set.num_frames());
  ASSERT_EQ(series.num_groups(), six.num_groups());
  long expected_windows = 0;
  for (const Motion& m : set.motions) expected_windows += m.num_frames() - 62 + 1;
  EXPECT_EQ(series.num_windows(), expected_windows);
  EXPECT_TRUE(std::is_sorted(series.window_starts.begin(), series.window_starts.end()));
  size_t seq = 0;
  for (long start : series.window_starts) {
    while (start >= series.sequence_offset[seq + 1]) ++seq;
    ASSERT_LE(start + 62, series.sequence_offset[seq + 1]);  // inside one sequence
  }
  // The last window of sequence 1 ends on its last frame; the next starts sequence 2.
  const auto last = std::lower_bound(series.window_starts.begin(), series.window_starts.end(),
                                     series.sequence_offset[2]);
  EXPECT_EQ(*(last - 1) + 62, series.sequence_offset[2]);
  EXPECT_EQ(*last, series.sequence_offset[2]);
  for (int s = 0; s < set.num_sequences(); ++s) {
    const Eigen::MatrixXd z =
        six.Normalize(EncodeFeatures(Representation::kSixD, set.motions[s].values));
    EXPECT_TRUE(CompareMatrices(
        series.values.middleRows(series.sequence_offset[s], set.motions[s].num_frames()),
        z.transpose(), 0.0));
  }
  // Test windows: per group, column w = the window's normalised frames.
  const TestWindowSelection sel = SelectP1TestWindows(set);
  const TestWindowData data = BuildTestWindows(set, sel, six);
  ASSERT_EQ(data.num_windows(), sel.num_windows());
  int expected_test = 0;
  for (const Motion& m : set.motions) expected_test += (m.num_frames() - 62 - 1) / 25 + 1;
  EXPECT_EQ(sel.num_windows(), expected_test);
  for (int w = 0; w < data.num_windows(); w += 7) {
    const WindowRef& ref = data.windows[w];
    const long row = series.sequence_offset[ref.sequence] + ref.start;
    for (int g : {0, 17, six.num_groups() - 1}) {
      ASSERT_TRUE(
          CompareMatrices(data.input[g].col(w), series.values.col(g).segment(row, 12), 0.0));
      ASSERT_TRUE(
          CompareMatrices(data.target[g].col(w), series.values.col(g).segment(row + 12, 50), 0.0));
    }
    ASSERT_TRUE(CompareMatrices(TrueFutureValues(set, ref, data.window),
                                set.motions[ref.sequence].values.middleCols(ref.start + 12, 50),
                                0.0));
  }
  EXPECT_THROW(TrueFutureValues(set, WindowRef{0, set.motions[0].num_frames() - 10}, data.window),
               std::invalid_argument);
}

// Everything that needs all P1 training frames, in one test so the data is read once.
TEST(DatasetTest, P1TrainingPruningNormalisationAndWindows) {
  if (kSanitized) GTEST_SKIP() << "all P1 training data: too slow under the sanitizers";
  const MotionSet train = LoadMotions(DataRoot(), TrainingSubjects(Protocol::kP1));
  EXPECT_EQ(train.num_sequences(), 150 - 16 - 4);  // 16 absent in S5/S7, 4 removed in S6/S8

  // 6D: 96 active dims; 6 per three-DoF joint, 2 (indices 3 and 5) per one-axis joint.
  const FeatureNormalization six = CalcFeatureNormalization(Representation::kSixD, train);
  EXPECT_EQ(six.num_groups(), 96);
  std::vector<std::vector<int>> per_joint(32);
  for (int i : six.active) per_joint[i / 6 + 1].push_back(i % 6);
  const std::set<int> one_axis(OneAxisJoints().begin(), OneAxisJoints().end());
  const std::set<int> dynamic(DynamicJoints().begin(), DynamicJoints().end());
  for (int j = 1; j < 32; ++j) {
    if (one_axis.count(j)) {
      EXPECT_THAT(per_joint[j], ElementsAre(3, 5)) << j;
      for (int k : {0, 1, 2, 4}) {
        EXPECT_NEAR(six.feature_mean[FeatureIndex(Representation::kSixD, j, k)], k == 0 ? 1.0 : 0.0,
                    1e-12);
      }
    } else if (dynamic.count(j) && j != 4 && j != 9) {
      EXPECT_EQ(per_joint[j].size(), 6u) << j;
    } else {
      EXPECT_TRUE(per_joint[j].empty()) << j;  // static joints
    }
  }
  // The fixture's GP 0: feature 0 (joint 1, R00).
  const auto fixture = testing::LoadJson(testing::FixturesDir() / "gp_p1_group.json");
  EXPECT_EQ(six.active[0], 0);
  EXPECT_NEAR(six.mean[0], fixture["norm_mean"].get<double>(), 1e-12);
  EXPECT_NEAR(six.std[0], fixture["norm_std"].get<double>(), 1e-12);

  // Expmap: 48 joint-angle dims; quaternion: 4 per three-DoF joint, 2 (w, x) per one-axis one.
  const FeatureNormalization exp = CalcFeatureNormalization(Representation::kExpmap, train);
  EXPECT_EQ(exp.num_groups(), 48);
  const FeatureNormalization quat = CalcFeatureNormalization(Representation::kQuaternion, train);
  EXPECT_EQ(quat.num_groups(), 14 * 4 + 6 * 2);

  // Training windows: H 12, F 50, stride 1, never crossing sequences. The reference run
  // trained on 142 763 of them (gp_p1_group.json "training").
  const TrainingSeries series =
      BuildTrainingSeries(train, six, DefaultWindowOptions(Protocol::kP1));
  EXPECT_EQ(series.num_windows(), fixture["training"]["num_data"].get<long>());
  EXPECT_EQ(series.values.rows(), train.num_frames());
  EXPECT_EQ(series.num_groups(), 96);
  for (size_t s = 0; s + 1 < series.sequence_offset.size(); ++s) {
    EXPECT_EQ(series.sequence_offset[s + 1] - series.sequence_offset[s],
              train.motions[s].num_frames());
  }
  size_t seq = 0;
  for (long start : series.window_starts) {
    while (start >= series.sequence_offset[seq + 1]) ++seq;
    ASSERT_LE(start + 62, series.sequence_offset[seq + 1]);  // inside one sequence
  }
  // Normalised training data have mean 0 and population std 1 in every group.
  const Eigen::VectorXd mean = series.values.colwise().mean();
  const Eigen::VectorXd var = (series.values.rowwise() - mean.transpose()).colwise().squaredNorm() /
                              static_cast<double>(series.values.rows());
  EXPECT_LT(mean.cwiseAbs().maxCoeff(), 1e-10);
  EXPECT_LT((var.array() - 1.0).abs().maxCoeff(), 1e-10);
  // A window read from the series is the sequence's own normalised frames.
  const Motion& m0 = train.motions[3];
  const Eigen::MatrixXd z0 = six.Normalize(EncodeFeatures(Representation::kSixD, m0.values));
  EXPECT_TRUE(CompareMatrices(series.values.col(17).segment(series.sequence_offset[3] + 40, 62),
                              z0.row(17).segment(40, 62).transpose(), 0.0));

  // Test windows as the GP sees them: the fixture's X_test (float32) and Y_test_normalised.
  const TestWindowSelection sel = SelectP1TestWindows(P1Test());
  const TestWindowData data = BuildTestWindows(P1Test(), sel, six);
  ASSERT_EQ(data.input.size(), 96u);
  EXPECT_EQ(data.input[0].rows(), 12);
  EXPECT_EQ(data.input[0].cols(), 2137);
  EXPECT_EQ(data.target[0].rows(), 50);
  for (size_t k = 0; k < fixture["test_windows"].size(); ++k) {
    const int w = fixture["test_windows"][k]["window_index"];
    const Eigen::VectorXd x = testing::JsonToVector(fixture["X_test"][k]);
    const Eigen::VectorXd y = testing::JsonToVector(fixture["Y_test_normalised"][k]);
    EXPECT_TRUE(CompareMatrices(data.input[0].col(w), x, 1e-5)) << w;
    EXPECT_TRUE(CompareMatrices(data.target[0].col(w), y, 1e-5)) << w;
  }

  // The inverse on a whole test sequence: normalise, refill, decode, FK = FK of the archive.
  const Motion& test_seq = P1Test().motions[10];
  const Eigen::MatrixXd f = EncodeFeatures(Representation::kSixD, test_seq.values);
  const Eigen::MatrixXd back = six.Denormalize(six.Normalize(f));
  KinematicsData kin(H36mSkeleton());
  double worst = 0.0;
  for (Eigen::Index t = 0; t < f.cols(); ++t) {
    const Eigen::Matrix3Xd expected =
        CalcJointPositionsFromArchiveFrame(H36mSkeleton(), test_seq.values.col(t));
    const Eigen::Matrix3Xd& got =
        CalcJointPositionsFromFeatures(H36mSkeleton(), Representation::kSixD, back.col(t), &kin);
    for (int j : KeptJoints()) worst = std::max(worst, (got.col(j) - expected.col(j)).norm());
  }
  EXPECT_LT(worst, 1e-6);  // m (MA's exp-map against re-orthonormalised 6D: ~1e-7 per bone)
  // Ground truth of a window: the archive frames after the inputs.
  const Eigen::MatrixXd truth = TrueFutureValues(P1Test(), sel.windows[450], sel.window);
  EXPECT_TRUE(CompareMatrices(
      truth, P1Test().motions[sel.windows[450].sequence].values.middleCols(825 + 12, 50), 0.0));
}

}  // namespace
}  // namespace foresight
