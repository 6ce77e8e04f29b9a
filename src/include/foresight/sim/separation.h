// Capsule geometry for every safety computation (safety.md 1): our own segment-segment closest
// points, signed capsule distance, the human body-part capsules of safety.md 1.2 and the minimum
// separation between a robot and a human, both given as sets of capsules.
//
// Frames: W is the work cell's world (z up, MuJoCo's world); every point here is measured and
// expressed in W [m]. The caller converts the archive's y-up frame before calling.
//
//   const auto human = CalcHumanCapsules(p_WJ);                 // 14 parts, HumanPart order
//   const SeparationResult r = CalcMinSeparation(robot, human);
//   r.min_separation;  // [m], negative = overlap; r.robot_index, r.human_index, r.p_W_robot ...
#pragma once

#include <Eigen/Core>
#include <limits>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace foresight::sim {

/// The set of points within `radius` of the segment p0-p1. p0 == p1 is a sphere.
///
/// A tapered capsule (shrink0 or shrink1 > 0) is the convex hull of the balls (p0, radius -
/// shrink0) and (p1, radius - shrink1): the union of the balls whose centre and radius run
/// linearly between the ends. The predicted regions of a body part are tapered (safety.md 3.2
/// names the larger end radius for the whole part; the hull of the two end balls contains every
/// point of the part as well, since the sigma of a point between two joints is at most the
/// interpolation of theirs). `radius` stays the largest radius, so code that reads only it sees
/// a plain capsule that contains the tapered one.
struct Capsule {
  Eigen::Vector3d p0 = Eigen::Vector3d::Zero();  ///< segment start, in W [m]
  Eigen::Vector3d p1 = Eigen::Vector3d::Zero();  ///< segment end, in W [m]
  double radius = 0.0;                           ///< [m], >= 0; the largest radius
  double shrink0 = 0.0;                          ///< radius - (radius at p0), in [0, radius] [m]
  double shrink1 = 0.0;                          ///< radius - (radius at p1), in [0, radius] [m]

  bool tapered() const { return shrink0 > 0.0 || shrink1 > 0.0; }
  double radius0() const { return radius - shrink0; }  ///< [m]
  double radius1() const { return radius - shrink1; }  ///< [m]

  /// The hull of the balls (p0, r0) and (p1, r1) (plain when r0 == r1).
  static Capsule Tapered(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, double r0,
                         double r1) {
    const double r = r0 > r1 ? r0 : r1;
    return Capsule{p0, p1, r, r - r0, r - r1};
  }
};

/// Closest points of two segments a = a0-a1 and b = b0-b1.
struct SegmentClosestPoints {
  double s = 0.0;  ///< parameter on a in [0, 1]: p_a = a0 + s (a1 - a0)
  double t = 0.0;  ///< parameter on b in [0, 1]
  Eigen::Vector3d p_a = Eigen::Vector3d::Zero();  ///< closest point on a, in W [m]
  Eigen::Vector3d p_b = Eigen::Vector3d::Zero();  ///< closest point on b, in W [m]
  double distance = 0.0;                          ///< |p_a - p_b| [m]
};

/// Closest points of segments a0-a1 and b0-b1 (clamped parametric solution). A degenerate
/// segment (length below 1e-12 m) is treated as a point; for parallel segments one of the
/// (non-unique) closest pairs is returned. Symmetric: swapping a and b gives the same distance
/// (and, where the closest pair is unique, swaps s/t and p_a/p_b).
SegmentClosestPoints CalcSegmentClosestPoints(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                              const Eigen::Vector3d& b0, const Eigen::Vector3d& b1);

/// Signed distance between two capsules and where it is attained.
struct CapsuleDistance {
  double distance = 0.0;  ///< |p_a - p_b| - r_a - r_b [m]; negative = overlap (safety.md 1.3)
  double s = 0.0;         ///< parameter of p_a on a's segment, in [0, 1]
  double t = 0.0;         ///< parameter of p_b on b's segment, in [0, 1]
  Eigen::Vector3d p_a = Eigen::Vector3d::Zero();  ///< closest point on a's axis segment, in W [m]
  Eigen::Vector3d p_b = Eigen::Vector3d::Zero();  ///< closest point on b's axis segment, in W [m]
};

/// Signed distance of two capsules, safety.md 1.3. Exact when at most one is tapered (p_b is
/// then the centre on b's axis of the ball that attains it); of two tapered capsules, a is
/// taken as its plain bounding capsule (a lower bound).
CapsuleDistance CalcCapsuleDistance(const Capsule& a, const Capsule& b);

/// A lower bound of CalcCapsuleDistance(a, b).distance, exact for plain capsules: the distance
/// of the plain capsules of the largest radii (closed form; the tapered search costs 30 point
/// distances, so callers taking a minimum test this first).
double CalcCapsuleDistanceLowerBound(const Capsule& a, const Capsule& b);

/// Signed distance from a point to a capsule, tapered or not, and the parameter t in [0, 1] of
/// the axis point whose ball attains it (exact outside; inside, minus the depth below the
/// nearest surface piece).
double CalcPointCapsuleDistance(const Eigen::Vector3d& p, const Capsule& c, double* t = nullptr);

/// The 14 human body parts of safety.md 1.2, in the order CalcHumanCapsules returns them.
enum class HumanPart {
  kHead,
  kTorso,
  kLeftUpperArm,
  kLeftForearm,
  kLeftHand,
  kRightUpperArm,
  kRightForearm,
  kRightHand,
  kLeftThigh,
  kLeftShank,
  kLeftFoot,
  kRightThigh,
  kRightShank,
  kRightFoot,
};
inline constexpr int kNumHumanParts = 14;

/// "head", "torso", "left_upper_arm", ..., "right_foot" (the names used in logs).
const char* HumanPartToString(HumanPart part);
/// The inverse of HumanPartToString; false (part untouched) for an unknown name.
bool StringToHumanPart(std::string_view name, HumanPart* part);

/// Default radii of safety.md 1.2 [m] (DIN 33402-2 95th percentile, as SaRA).
struct HumanBodyOptions {
  double head_radius = 0.12;       ///< sphere on Head
  double torso_radius = 0.22;      ///< Hips -> Neck
  double upper_arm_radius = 0.10;  ///< Arm -> ForeArm
  double forearm_radius = 0.066;   ///< ForeArm -> Hand
  double hand_radius = 0.10;       ///< sphere on Hand (covers the hand end site)
  double thigh_radius = 0.09;      ///< UpLeg -> Leg
  double shank_radius = 0.07;      ///< Leg -> Foot
  double foot_radius = 0.06;       ///< Foot -> ToeBase
  /// False with *error like "HumanBodyOptions::head_radius = -1; must be >= 0".
  bool IsValid(std::string* error) const;
};

/// One row of the body-part table: the capsule from joint_from to joint_to (equal for a sphere).
struct HumanPartSpec {
  HumanPart part;
  int joint_from;  ///< H3.6M joint id (skeleton.h)
  int joint_to;    ///< H3.6M joint id; == joint_from for a sphere
};
/// The table of safety.md 1.2 in HumanPart order (kNumHumanParts rows), with H3.6M ids:
/// Hips 0, Neck 13, Head 14, LeftArm 17, LeftForeArm 18, LeftHand 19, RightArm 25,
/// RightForeArm 26, RightHand 27, LeftUpLeg 6, LeftLeg 7, LeftFoot 8, LeftToeBase 9,
/// RightUpLeg 1, RightLeg 2, RightFoot 3, RightToeBase 4.
std::span<const HumanPartSpec> HumanPartTable();
/// The radius HumanBodyOptions gives to a part [m].
double HumanPartRadius(HumanPart part, const HumanBodyOptions& options);

/// The 14 body-part capsules from joint positions.
/// @param[in] p_WJ (3 x 32) position of each H3.6M joint origin J, in W [m]
/// @returns kNumHumanParts capsules in HumanPart order, in W
/// @throws std::invalid_argument if p_WJ.cols() != 32 or options are invalid
std::vector<Capsule> CalcHumanCapsules(const Eigen::Ref<const Eigen::Matrix3Xd>& p_WJ,
                                       const HumanBodyOptions& options = {});

/// Signed distance of one (robot capsule, human capsule) pair.
struct PairSeparation {
  int robot_index = -1;   ///< index into the robot capsules
  int human_index = -1;   ///< index into the human capsules
  double distance = 0.0;  ///< signed capsule distance [m]
  double s_robot = 0.0;   ///< parameter of p_W_robot on the robot capsule's segment, [0, 1]
  Eigen::Vector3d p_W_robot = Eigen::Vector3d::Zero();  ///< closest point on the robot axis [m]
  Eigen::Vector3d p_W_human = Eigen::Vector3d::Zero();  ///< closest point on the human axis [m]
};

/// All robot x human pairs, row-major: pairs[i * human.size() + j] is (robot i, human j).
/// `pairs` is resized; reuse it across steps to avoid allocation.
void CalcPairSeparations(std::span<const Capsule> robot, std::span<const Capsule> human,
                         std::vector<PairSeparation>* pairs);

/// The minimum separation between two capsule sets (safety.md 1.3).
struct SeparationResult {
  /// min over all pairs of the signed distance [m]; +infinity when either set is empty.
  double min_separation = std::numeric_limits<double>::infinity();
  int robot_index = -1;  ///< robot capsule of the closest pair (-1 if none)
  int human_index = -1;  ///< human capsule of the closest pair (-1 if none)
  Eigen::Vector3d p_W_robot = Eigen::Vector3d::Zero();  ///< closest point on the robot axis [m]
  Eigen::Vector3d p_W_human = Eigen::Vector3d::Zero();  ///< closest point on the human axis [m]
  /// Unit vector from p_W_robot to p_W_human (the direction of the directed speed, safety.md
  /// 2.1); zero when the two axis points coincide.
  Eigen::Vector3d n_W = Eigen::Vector3d::Zero();
  /// (human.size()) min over robot capsules of the distance to each human capsule [m]
  std::vector<double> min_separation_by_human;
};

/// Minimum over all robot-capsule x human-capsule pairs.
SeparationResult CalcMinSeparation(std::span<const Capsule> robot, std::span<const Capsule> human);

/// The unit vector from a to b; zero if |b - a| < 1e-12 m.
Eigen::Vector3d UnitVectorOrZero(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

}  // namespace foresight::sim
