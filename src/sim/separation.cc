// Implementation of foresight/sim/separation.h.
#include "foresight/sim/separation.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <sstream>

#include "foresight/predictor/error.h"

namespace foresight::sim {

namespace {

// Below this squared length a segment is a point (1e-12 m).
constexpr double kDegenerateLengthSquared = 1e-24;
// Segments whose direction cross product is this small, relative to their lengths, are treated
// as parallel: the unclamped solution is then ill-conditioned, and any s with the matching t
// gives the minimum once both are clamped.
constexpr double kParallelTolerance = 1e-12;

double Clamp01(double x) { return std::clamp(x, 0.0, 1.0); }

// H3.6M joint ids (evaluation.md section 3; the names are checked against skeleton.h by
// tests/sim/separation_test.cc).
constexpr int kHips = 0;
constexpr int kRightUpLeg = 1;
constexpr int kRightLeg = 2;
constexpr int kRightFoot = 3;
constexpr int kRightToeBase = 4;
constexpr int kLeftUpLeg = 6;
constexpr int kLeftLeg = 7;
constexpr int kLeftFoot = 8;
constexpr int kLeftToeBase = 9;
constexpr int kNeck = 13;
constexpr int kHead = 14;
constexpr int kLeftArm = 17;
constexpr int kLeftForeArm = 18;
constexpr int kLeftHand = 19;
constexpr int kRightArm = 25;
constexpr int kRightForeArm = 26;
constexpr int kRightHand = 27;

constexpr std::array<HumanPartSpec, kNumHumanParts> kPartTable = {{
    {HumanPart::kHead, kHead, kHead},
    {HumanPart::kTorso, kHips, kNeck},
    {HumanPart::kLeftUpperArm, kLeftArm, kLeftForeArm},
    {HumanPart::kLeftForearm, kLeftForeArm, kLeftHand},
    {HumanPart::kLeftHand, kLeftHand, kLeftHand},
    {HumanPart::kRightUpperArm, kRightArm, kRightForeArm},
    {HumanPart::kRightForearm, kRightForeArm, kRightHand},
    {HumanPart::kRightHand, kRightHand, kRightHand},
    {HumanPart::kLeftThigh, kLeftUpLeg, kLeftLeg},
    {HumanPart::kLeftShank, kLeftLeg, kLeftFoot},
    {HumanPart::kLeftFoot, kLeftFoot, kLeftToeBase},
    {HumanPart::kRightThigh, kRightUpLeg, kRightLeg},
    {HumanPart::kRightShank, kRightLeg, kRightFoot},
    {HumanPart::kRightFoot, kRightFoot, kRightToeBase},
}};

constexpr std::array<const char*, kNumHumanParts> kPartNames = {
    "head",          "torso",      "left_upper_arm", "left_forearm", "left_hand", "right_upper_arm",
    "right_forearm", "right_hand", "left_thigh",     "left_shank",   "left_foot", "right_thigh",
    "right_shank",   "right_foot"};

}  // namespace

SegmentClosestPoints CalcSegmentClosestPoints(const Eigen::Vector3d& a0, const Eigen::Vector3d& a1,
                                              const Eigen::Vector3d& b0,
                                              const Eigen::Vector3d& b1) {
  // Minimise |a0 + s d_a - b0 - t d_b|^2 over the unit square (s, t): solve the unclamped
  // normal equations, clamp s, recompute t for that s and clamp it, then recompute s for the
  // clamped t. Each step is the exact minimiser along one edge, so the result is the minimum.
  const Eigen::Vector3d d_a = a1 - a0;
  const Eigen::Vector3d d_b = b1 - b0;
  const Eigen::Vector3d r = a0 - b0;
  const double aa = d_a.squaredNorm();
  const double bb = d_b.squaredNorm();
  const double rb = d_b.dot(r);
  double s = 0.0;
  double t = 0.0;
  if (aa <= kDegenerateLengthSquared && bb <= kDegenerateLengthSquared) {
    // Two points.
  } else if (aa <= kDegenerateLengthSquared) {
    t = Clamp01(rb / bb);  // point a0 against segment b
  } else {
    const double ra = d_a.dot(r);
    if (bb <= kDegenerateLengthSquared) {
      s = Clamp01(-ra / aa);  // segment a against point b0
    } else {
      const double ab = d_a.dot(d_b);
      const double denom = aa * bb - ab * ab;  // = |d_a x d_b|^2 >= 0
      if (denom > kParallelTolerance * aa * bb) {
        s = Clamp01((ab * rb - ra * bb) / denom);
      } else {
        // Parallel: pick the point of a nearest to b0's foot, any s works before clamping t.
        s = 0.0;
      }
      t = (ab * s + rb) / bb;
      if (t < 0.0) {
        t = 0.0;
        s = Clamp01(-ra / aa);
      } else if (t > 1.0) {
        t = 1.0;
        s = Clamp01((ab - ra) / aa);
      }
    }
  }
  SegmentClosestPoints result;
  result.s = s;
  result.t = t;
  result.p_a = a0 + s * d_a;
  result.p_b = b0 + t * d_b;
  result.distance = (result.p_a - result.p_b).norm();
  return result;
}

double CalcPointCapsuleDistance(const Eigen::Vector3d& p, const Capsule& c, double* t_out) {
  const Eigen::Vector3d axis = c.p1 - c.p0;
  const double length = axis.norm();
  const double r0 = c.radius0(), r1 = c.radius1();
  double t = 0.0, d = 0.0;
  if (length * length <= kDegenerateLengthSquared || length <= std::abs(r0 - r1)) {
    // One end ball contains the other: the hull is that ball.
    t = r0 >= r1 ? 0.0 : 1.0;
    d = (p - (t == 0.0 ? c.p0 : c.p1)).norm() - std::max(r0, r1);
  } else {
    // In the plane of the axis and p: y along the axis from p0, x >= 0 away from it. The
    // surface is the ball of p0, the line tangent to both balls (outward normal n = (sin phi,
    // cos phi) with sin phi = (r0 - r1) / L), then the ball of p1. u = (cos phi, -sin phi)
    // runs along the tangent line, from 0 at p0's tangent point to L cos phi at p1's.
    const Eigen::Vector3d rel = p - c.p0;
    const double y = rel.dot(axis) / length;
    const double x = std::sqrt(std::max(0.0, rel.squaredNorm() - y * y));
    const double sin_phi = (r0 - r1) / length;
    const double cos_phi = std::sqrt(1.0 - sin_phi * sin_phi);
    const double u = y * cos_phi - x * sin_phi;
    const double u_end = length * cos_phi;
    if (u <= 0.0) {
      t = 0.0;
      d = rel.norm() - r0;
    } else if (u >= u_end) {
      t = 1.0;
      d = (p - c.p1).norm() - r1;
    } else {
      t = u / u_end;  // the touching ball's centre moves linearly along the tangent
      d = y * sin_phi + x * cos_phi - r0;
    }
  }
  if (t_out != nullptr) *t_out = t;
  return d;
}

double CalcCapsuleDistanceLowerBound(const Capsule& a, const Capsule& b) {
  return CalcSegmentClosestPoints(a.p0, a.p1, b.p0, b.p1).distance - a.radius - b.radius;
}

CapsuleDistance CalcCapsuleDistance(const Capsule& a, const Capsule& b) {
  if (b.tapered() || a.tapered()) {
    // The distance from a's axis to the tapered capsule is a convex function of the axis
    // parameter (the signed distance of a convex set is convex): golden-section search.
    const bool swap = !b.tapered();
    const Capsule& plain = swap ? b : a;  // (both tapered: a as its bounding capsule)
    const Capsule& cone = swap ? a : b;
    const Eigen::Vector3d d = plain.p1 - plain.p0;
    auto f = [&](double s) { return CalcPointCapsuleDistance(plain.p0 + s * d, cone); };
    double lo = 0.0, hi = 1.0;
    if (d.squaredNorm() > kDegenerateLengthSquared) {
      constexpr double kInvPhi = 0.6180339887498949;
      double x1 = hi - kInvPhi * (hi - lo), x2 = lo + kInvPhi * (hi - lo);
      double f1 = f(x1), f2 = f(x2);
      // 0.618^30 < 1e-6 of the segment; the distance's error is second order in that.
      for (int i = 0; i < 30; ++i) {
        if (f1 <= f2) {
          hi = x2;
          x2 = x1;
          f2 = f1;
          x1 = hi - kInvPhi * (hi - lo);
          f1 = f(x1);
        } else {
          lo = x1;
          x1 = x2;
          f1 = f2;
          x2 = lo + kInvPhi * (hi - lo);
          f2 = f(x2);
        }
      }
    }
    double s = 0.5 * (lo + hi);
    // The minimum may sit at an end, which the interior search only approaches.
    double f_s = f(s);
    for (double end : {0.0, 1.0}) {
      if (const double f_end = f(end); f_end <= f_s) s = end, f_s = f_end;
    }
    double t = 0.0;
    const Eigen::Vector3d p_plain = plain.p0 + s * d;
    CapsuleDistance result;
    result.distance = CalcPointCapsuleDistance(p_plain, cone, &t) - plain.radius;
    const Eigen::Vector3d p_cone = cone.p0 + t * (cone.p1 - cone.p0);
    result.s = swap ? t : s;
    result.t = swap ? s : t;
    result.p_a = swap ? p_cone : p_plain;
    result.p_b = swap ? p_plain : p_cone;
    return result;
  }
  const SegmentClosestPoints c = CalcSegmentClosestPoints(a.p0, a.p1, b.p0, b.p1);
  CapsuleDistance result;
  result.distance = c.distance - a.radius - b.radius;
  result.s = c.s;
  result.t = c.t;
  result.p_a = c.p_a;
  result.p_b = c.p_b;
  return result;
}

const char* HumanPartToString(HumanPart part) {
  const int i = static_cast<int>(part);
  FORESIGHT_THROW_UNLESS(i >= 0 && i < kNumHumanParts);
  return kPartNames[i];
}

bool StringToHumanPart(std::string_view name, HumanPart* part) {
  for (int i = 0; i < kNumHumanParts; ++i) {
    if (name == kPartNames[i]) {
      *part = static_cast<HumanPart>(i);
      return true;
    }
  }
  return false;
}

bool HumanBodyOptions::IsValid(std::string* error) const {
  const std::array<std::pair<const char*, double>, 8> fields = {{
      {"head_radius", head_radius},
      {"torso_radius", torso_radius},
      {"upper_arm_radius", upper_arm_radius},
      {"forearm_radius", forearm_radius},
      {"hand_radius", hand_radius},
      {"thigh_radius", thigh_radius},
      {"shank_radius", shank_radius},
      {"foot_radius", foot_radius},
  }};
  for (const auto& [name, value] : fields) {
    if (!(std::isfinite(value) && value >= 0.0)) {
      if (error != nullptr) {
        std::ostringstream out;
        out << "HumanBodyOptions::" << name << " = " << value << "; must be >= 0 and finite";
        *error = out.str();
      }
      return false;
    }
  }
  return true;
}

std::span<const HumanPartSpec> HumanPartTable() { return kPartTable; }

double HumanPartRadius(HumanPart part, const HumanBodyOptions& options) {
  switch (part) {
    case HumanPart::kHead:
      return options.head_radius;
    case HumanPart::kTorso:
      return options.torso_radius;
    case HumanPart::kLeftUpperArm:
    case HumanPart::kRightUpperArm:
      return options.upper_arm_radius;
    case HumanPart::kLeftForearm:
    case HumanPart::kRightForearm:
      return options.forearm_radius;
    case HumanPart::kLeftHand:
    case HumanPart::kRightHand:
      return options.hand_radius;
    case HumanPart::kLeftThigh:
    case HumanPart::kRightThigh:
      return options.thigh_radius;
    case HumanPart::kLeftShank:
    case HumanPart::kRightShank:
      return options.shank_radius;
    case HumanPart::kLeftFoot:
    case HumanPart::kRightFoot:
      return options.foot_radius;
  }
  FORESIGHT_THROW_UNLESS(false, "unknown HumanPart " + std::to_string(static_cast<int>(part)));
  return 0.0;
}

std::vector<Capsule> CalcHumanCapsules(const Eigen::Ref<const Eigen::Matrix3Xd>& p_WJ,
                                       const HumanBodyOptions& options) {
  FORESIGHT_THROW_UNLESS(p_WJ.cols() == 32,
                         "p_WJ has " + std::to_string(p_WJ.cols()) + " columns, expected 32");
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  std::vector<Capsule> capsules(kNumHumanParts);
  for (int i = 0; i < kNumHumanParts; ++i) {
    const HumanPartSpec& spec = kPartTable[i];
    capsules[i].p0 = p_WJ.col(spec.joint_from);
    capsules[i].p1 = p_WJ.col(spec.joint_to);
    capsules[i].radius = HumanPartRadius(spec.part, options);
  }
  return capsules;
}

void CalcPairSeparations(std::span<const Capsule> robot, std::span<const Capsule> human,
                         std::vector<PairSeparation>* pairs) {
  FORESIGHT_THROW_UNLESS(pairs != nullptr);
  const int num_robot = static_cast<int>(robot.size());
  const int num_human = static_cast<int>(human.size());
  pairs->resize(static_cast<size_t>(num_robot) * num_human);
  for (int i = 0; i < num_robot; ++i) {
    for (int j = 0; j < num_human; ++j) {
      const CapsuleDistance c = CalcCapsuleDistance(robot[i], human[j]);
      PairSeparation& pair = (*pairs)[static_cast<size_t>(i) * num_human + j];
      pair.robot_index = i;
      pair.human_index = j;
      pair.distance = c.distance;
      pair.s_robot = c.s;
      pair.p_W_robot = c.p_a;
      pair.p_W_human = c.p_b;
    }
  }
}

SeparationResult CalcMinSeparation(std::span<const Capsule> robot, std::span<const Capsule> human) {
  SeparationResult result;
  result.min_separation_by_human.assign(human.size(), std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < robot.size(); ++i) {
    for (size_t j = 0; j < human.size(); ++j) {
      const CapsuleDistance c = CalcCapsuleDistance(robot[i], human[j]);
      result.min_separation_by_human[j] = std::min(result.min_separation_by_human[j], c.distance);
      if (c.distance < result.min_separation) {
        result.min_separation = c.distance;
        result.robot_index = static_cast<int>(i);
        result.human_index = static_cast<int>(j);
        result.p_W_robot = c.p_a;
        result.p_W_human = c.p_b;
      }
    }
  }
  if (result.robot_index >= 0) {
    result.n_W = UnitVectorOrZero(result.p_W_robot, result.p_W_human);
  }
  return result;
}

Eigen::Vector3d UnitVectorOrZero(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double norm = d.norm();
  if (norm < 1e-12) return Eigen::Vector3d::Zero();
  return d / norm;
}

}  // namespace foresight::sim
