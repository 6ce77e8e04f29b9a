// Implementation of foresight/predictor/skeleton.h: the table of evaluation.md section 3.
#include "foresight/predictor/skeleton.h"

#include <array>
#include <utility>

namespace foresight {

namespace {

struct JointRow {
  const char* name;
  int parent;
  double offset_mm[3];  // (x, y, z) from the parent's origin, in the parent's frame [mm]
};

// evaluation.md section 3 (MA _some_variables, MO h36m_skeleton.yaml, HT metadata.py).
constexpr std::array<JointRow, kNumJoints> kJointTable = {{
    {"Hips", -1, {0, 0, 0}},
    {"RightUpLeg", 0, {-132.948591, 0, 0}},
    {"RightLeg", 1, {0, -442.894612, 0}},
    {"RightFoot", 2, {0, -454.206447, 0}},
    {"RightToeBase", 3, {0, 0, 162.767078}},
    {"Site", 4, {0, 0, 74.999437}},
    {"LeftUpLeg", 0, {132.948826, 0, 0}},
    {"LeftLeg", 6, {0, -442.894413, 0}},
    {"LeftFoot", 7, {0, -454.20659, 0}},
    {"LeftToeBase", 8, {0, 0, 162.767426}},
    {"Site", 9, {0, 0, 74.999948}},
    {"Spine", 0, {0, 0.1, 0}},
    {"Spine1", 11, {0, 233.383263, 0}},
    {"Neck", 12, {0, 257.077681, 0}},
    {"Head", 13, {0, 121.134938, 0}},
    {"Site", 14, {0, 115.002227, 0}},
    {"LeftShoulder", 12, {0, 257.077681, 0}},
    {"LeftArm", 16, {0, 151.034226, 0}},
    {"LeftForeArm", 17, {0, 278.882773, 0}},
    {"LeftHand", 18, {0, 251.733451, 0}},
    {"LeftHandThumb", 19, {0, 0, 0}},
    {"Site", 20, {0, 0, 99.999627}},
    {"LeftWristEnd", 19, {0, 100.000188, 0}},
    {"Site", 22, {0, 0, 0}},
    {"RightShoulder", 12, {0, 257.077681, 0}},
    {"RightArm", 24, {0, 151.031437, 0}},
    {"RightForeArm", 25, {0, 278.892924, 0}},
    {"RightHand", 26, {0, 251.72868, 0}},
    {"RightHandThumb", 27, {0, 0, 0}},
    {"Site", 28, {0, 0, 99.999888}},
    {"RightWristEnd", 27, {0, 137.499922, 0}},
    {"Site", 30, {0, 0, 0}},
}};

constexpr std::array<int, 16> kKept = {1, 2, 3, 6, 7, 8, 12, 13, 14, 15, 17, 18, 19, 25, 26, 27};
constexpr std::array<int, 16> kIgnored = {0,  4,  5,  9,  10, 11, 16, 20,
                                          21, 22, 23, 24, 28, 29, 30, 31};
constexpr std::array<int, 12> kStatic = {0, 5, 10, 15, 20, 21, 22, 23, 28, 29, 30, 31};
constexpr std::array<int, 20> kDynamic = {1,  2,  3,  4,  6,  7,  8,  9,  11, 12,
                                          13, 14, 16, 17, 18, 19, 24, 25, 26, 27};
constexpr std::array<int, 6> kOneAxis = {2, 4, 7, 9, 18, 26};
// (left, right): the legs' chains, then the shoulders' and arms' chains.
constexpr std::array<std::pair<int, int>, 13> kLeftRight = {{{6, 1},
                                                             {7, 2},
                                                             {8, 3},
                                                             {9, 4},
                                                             {10, 5},
                                                             {16, 24},
                                                             {17, 25},
                                                             {18, 26},
                                                             {19, 27},
                                                             {20, 28},
                                                             {21, 29},
                                                             {22, 30},
                                                             {23, 31}}};

Skeleton MakeH36mSkeleton() {
  Skeleton s;
  s.name.reserve(kNumJoints);
  s.parent.reserve(kNumJoints);
  s.p_PJ.resize(3, kNumJoints);
  for (int j = 0; j < kNumJoints; ++j) {
    const JointRow& row = kJointTable[j];
    s.name.emplace_back(row.name);
    s.parent.push_back(row.parent);
    // The one mm -> m conversion of the skeleton (style.md 2.2).
    for (int c = 0; c < 3; ++c) s.p_PJ(c, j) = row.offset_mm[c] / 1000.0;
  }
  return s;
}

}  // namespace

const Skeleton& H36mSkeleton() {
  static const Skeleton skeleton = MakeH36mSkeleton();
  return skeleton;
}

std::span<const int> KeptJoints() { return kKept; }
std::span<const int> IgnoredJoints() { return kIgnored; }
std::span<const int> StaticJoints() { return kStatic; }
std::span<const int> DynamicJoints() { return kDynamic; }
std::span<const int> OneAxisJoints() { return kOneAxis; }
std::span<const std::pair<int, int>> LeftRightPairs() { return kLeftRight; }

}  // namespace foresight
