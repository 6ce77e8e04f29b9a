// Implementation of foresight/sim/safety_metrics.h.
#include "foresight/sim/safety_metrics.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <type_traits>

#include "enum_names.h"
#include "foresight/predictor/error.h"
#include "foresight/sim/panda.h"
#include "foresight/sim/scene.h"
#include "json_util.h"
#include "numeric.h"

namespace foresight::sim {

namespace {

// Below this length [m] a segment is a point (as CalcSegmentClosestPoints).
constexpr double kDegenerateLength = 1e-12;

using internal::ToName;

constexpr std::array<const char*, kNumBodyRegions> kBodyRegionNames = {
    "skull_forehead",  "face",         "neck",       "back_shoulders",
    "chest",           "abdomen",      "pelvis",     "upper_arm_elbow",
    "lower_arm_wrist", "hand_fingers", "thigh_knee", "lower_leg"};

// safety.md 7.1: F [N], k [N/mm] -> [N/m], m_H [kg], never acceptable, in BodyRegion order.
constexpr double kNPerMm = 1000.0;
const std::array<BodyRegionLimits, kNumBodyRegions> kBodyRegionTable = {{
    {130, 150 * kNPerMm, 4.4, true},  // skull/forehead
    {65, 75 * kNPerMm, 4.4, true},    // face
    {150, 50 * kNPerMm, 1.2, false},  // neck
    {210, 35 * kNPerMm, 40, false},   // back/shoulders
    {140, 25 * kNPerMm, 40, false},   // chest
    {110, 10 * kNPerMm, 40, false},   // abdomen
    {180, 25 * kNPerMm, 40, false},   // pelvis
    {150, 30 * kNPerMm, 3, false},    // upper arm/elbow
    {160, 40 * kNPerMm, 2, false},    // lower arm/wrist
    {140, 75 * kNPerMm, 0.6, false},  // hand/fingers
    {220, 50 * kNPerMm, 75, false},   // thigh/knee
    {130, 60 * kNPerMm, 75, false},   // lower leg
}};

// Squared distance of point p to the box and the closest box point.
double PointBoxDistanceSquared(const Eigen::Vector3d& p, const AxisAlignedBox& box,
                               Eigen::Vector3d* p_box) {
  *p_box = p.cwiseMax(box.min_W).cwiseMin(box.max_W);
  return (p - *p_box).squaredNorm();
}

// Rising-edge counter: counts when `now` turns true.
void CountEpisode(bool now, bool* before, int* count) {
  if (now && !*before) ++*count;
  *before = now;
}

using internal::FiniteOrNull;

// Percentile q in [0, 1] of finite-or-infinite values (NaN dropped), linear interpolation
// between order statistics at rank q (n - 1); +infinity when empty.
double Percentile(std::vector<double> values, double q) {
  std::erase_if(values, [](double v) { return std::isnan(v); });
  if (values.empty()) return kInfinity;
  std::sort(values.begin(), values.end());
  const double rank = q * static_cast<double>(values.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(rank));
  const size_t hi = std::min(lo + 1, values.size() - 1);
  const double frac = rank - static_cast<double>(lo);
  if (frac == 0.0 || values[hi] == values[lo]) return values[lo];
  return values[lo] + frac * (values[hi] - values[lo]);
}

}  // namespace

// ---- Hindsight safety ------------------------------------------------------------------------

double CalcHindsightWindow(double v, const SsmOptions& options) {
  return options.reaction_time + v / options.braking_deceleration;
}

double CalcHindsightStopDistance(double v, const SsmOptions& options) {
  return v * options.reaction_time + v * v / (2.0 * options.braking_deceleration) +
         options.robot_uncertainty;
}

double CalcHindsightMargin(std::span<const Capsule> robot_now, double v,
                           std::span<const std::vector<Capsule>> true_window,
                           const SsmOptions& options) {
  FORESIGHT_THROW_UNLESS(std::isfinite(v) && v >= 0, "v = " + std::to_string(v));
  // The executed-stop form with every capsule at speed v and a constant deceleration a_s
  // (T_s = v / a_s, so v T_s / 2 = v^2 / (2 a_s)).
  const CapsuleVelocity uniform{Eigen::Vector3d(v, 0, 0), Eigen::Vector3d(v, 0, 0)};
  const std::vector<CapsuleVelocity> velocity(robot_now.size(), uniform);
  return CalcHindsightMargin(robot_now, velocity, v / options.braking_deceleration, true_window,
                             options);
}

double CalcHindsightMargin(std::span<const Capsule> robot_now,
                           std::span<const CapsuleVelocity> velocity, double stop_time,
                           std::span<const std::vector<Capsule>> true_window,
                           const SsmOptions& options) {
  FORESIGHT_THROW_UNLESS(velocity.size() == robot_now.size());
  FORESIGHT_THROW_UNLESS(std::isfinite(stop_time) && stop_time >= 0,
                         "stop_time = " + std::to_string(stop_time));
  const double reach_time = options.reaction_time + 0.5 * stop_time;
  double margin = kInfinity;
  for (const std::vector<Capsule>& human : true_window) {
    for (size_t i = 0; i < robot_now.size(); ++i) {
      for (const Capsule& h : human) {
        const double v = std::max(velocity[i].v0.norm(), velocity[i].v1.norm());
        margin = std::min(margin, CalcCapsuleDistance(robot_now[i], h).distance - v * reach_time -
                                      options.robot_uncertainty);
      }
    }
  }
  return margin;
}

// ---- Contact energy --------------------------------------------------------------------------

const char* BodyRegionToString(BodyRegion region) { return ToName(region, kBodyRegionNames); }

const BodyRegionLimits& GetBodyRegionLimits(BodyRegion region) {
  const auto i = static_cast<size_t>(region);
  FORESIGHT_THROW_UNLESS(i < kBodyRegionTable.size(), "region " + std::to_string(i));
  return kBodyRegionTable[i];
}

BodyRegion BodyRegionOfPart(HumanPart part) {
  switch (part) {
    case HumanPart::kHead:
      return BodyRegion::kFace;
    case HumanPart::kTorso:
      return BodyRegion::kChest;
    case HumanPart::kLeftUpperArm:
    case HumanPart::kRightUpperArm:
      return BodyRegion::kUpperArmElbow;
    case HumanPart::kLeftForearm:
    case HumanPart::kRightForearm:
      return BodyRegion::kLowerArmWrist;
    case HumanPart::kLeftHand:
    case HumanPart::kRightHand:
      return BodyRegion::kHandFingers;
    case HumanPart::kLeftThigh:
    case HumanPart::kRightThigh:
      return BodyRegion::kThighKnee;
    case HumanPart::kLeftShank:
    case HumanPart::kRightShank:
    case HumanPart::kLeftFoot:
    case HumanPart::kRightFoot:
      return BodyRegion::kLowerLeg;
  }
  FORESIGHT_THROW_UNLESS(false, "part " + std::to_string(static_cast<int>(part)));
  return BodyRegion::kChest;
}

double CalcReducedMass(double human_mass, double robot_mass) {
  return 1.0 / (1.0 / human_mass + 1.0 / robot_mass);
}

double CalcMaxContactEnergy(BodyRegion region) {
  const BodyRegionLimits& r = GetBodyRegionLimits(region);
  const double f_transient = 2.0 * r.force;
  return f_transient * f_transient / (2.0 * r.stiffness);
}

double CalcMaxRelativeSpeed(BodyRegion region, double robot_effective_mass) {
  const BodyRegionLimits& r = GetBodyRegionLimits(region);
  const double mu = CalcReducedMass(r.human_mass, robot_effective_mass);
  return 2.0 * r.force / std::sqrt(mu * r.stiffness);
}

double CalcContactEnergyRatio(HumanPart part, double v_rel, double robot_effective_mass) {
  FORESIGHT_THROW_UNLESS(std::isfinite(v_rel), "v_rel = " + std::to_string(v_rel));
  FORESIGHT_THROW_UNLESS(robot_effective_mass > 0 && std::isfinite(robot_effective_mass),
                         "robot_effective_mass = " + std::to_string(robot_effective_mass));
  const BodyRegion region = BodyRegionOfPart(part);
  const BodyRegionLimits& r = GetBodyRegionLimits(region);
  if (v_rel == 0.0) return 0.0;
  if (r.never_acceptable) return kInfinity;
  const double mu = CalcReducedMass(r.human_mass, robot_effective_mass);
  const double energy = 0.5 * mu * v_rel * v_rel;
  return energy / CalcMaxContactEnergy(region);
}

double PandaEffectiveMass() {
  const PandaFacts& f = Panda();
  return f.link_mass.sum() / 2.0 + f.hand_mass;
}

// ---- Static and self collisions --------------------------------------------------------------

AxisAlignedBox TableBox() {
  return {Eigen::Vector3d(-0.6, -0.45, 0.0), Eigen::Vector3d(0.6, 0.45, kTableHeight)};
}

SegmentBoxClosestPoints CalcSegmentBoxClosestPoints(const Eigen::Vector3d& p0,
                                                    const Eigen::Vector3d& p1,
                                                    const AxisAlignedBox& box) {
  const Eigen::Vector3d u = p1 - p0;
  SegmentBoxClosestPoints best;
  double best_d2 = kInfinity;
  auto consider = [&](double s) {
    const Eigen::Vector3d p = p0 + s * u;
    Eigen::Vector3d p_box;
    const double d2 = PointBoxDistanceSquared(p, box, &p_box);
    if (d2 < best_d2) {
      best_d2 = d2;
      best.s = s;
      best.p_segment = p;
      best.p_box = p_box;
    }
  };
  if (u.norm() < kDegenerateLength) {
    consider(0.0);
    best.distance = std::sqrt(best_d2);
    return best;
  }
  // Breakpoints: where the segment crosses a face plane. Between two of them each axis is
  // either below, inside or above the box's slab, so the squared distance is one quadratic.
  std::array<double, 8> breaks{};
  int n = 0;
  breaks[n++] = 0.0;
  breaks[n++] = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (u[i] == 0.0) continue;
    for (const double plane : {box.min_W[i], box.max_W[i]}) {
      const double s = (plane - p0[i]) / u[i];
      if (s > 0.0 && s < 1.0) breaks[n++] = s;
    }
  }
  // Insertion sort of the few breakpoints (std::sort on a short std::array trips GCC 12's
  // -Warray-bounds).
  for (int i = 1; i < n; ++i) {
    for (int k = i; k > 0 && breaks[k - 1] > breaks[k]; --k) std::swap(breaks[k - 1], breaks[k]);
  }
  for (int k = 0; k + 1 < n; ++k) {
    const double sa = breaks[k], sb = breaks[k + 1];
    consider(sa);
    if (!(sb > sa)) continue;
    // Quadratic a s^2 + b s (+ c) over the axes outside the slab at the piece's middle.
    const Eigen::Vector3d p_mid = p0 + 0.5 * (sa + sb) * u;
    double a = 0.0, b = 0.0;
    for (int i = 0; i < 3; ++i) {
      double bound;
      if (p_mid[i] < box.min_W[i]) {
        bound = box.min_W[i];
      } else if (p_mid[i] > box.max_W[i]) {
        bound = box.max_W[i];
      } else {
        continue;
      }
      a += u[i] * u[i];
      b += 2.0 * u[i] * (p0[i] - bound);
    }
    if (a > 0.0) consider(std::clamp(-b / (2.0 * a), sa, sb));
  }
  consider(1.0);
  best.distance = std::sqrt(best_d2);
  return best;
}

double CalcCapsuleBoxDistance(const Capsule& capsule, const AxisAlignedBox& box) {
  return CalcSegmentBoxClosestPoints(capsule.p0, capsule.p1, box).distance - capsule.radius;
}

int CountStaticCollisions(std::span<const Capsule> robot, std::span<const std::string> names) {
  FORESIGHT_THROW_UNLESS(
      robot.size() == names.size(),
      std::to_string(robot.size()) + " capsules but " + std::to_string(names.size()) + " names");
  const AxisAlignedBox table = TableBox();
  int count = 0;
  for (size_t i = 0; i < robot.size(); ++i) {
    if (names[i] == "link0" || names[i] == "link1") continue;
    if (CalcCapsuleBoxDistance(robot[i], table) < 0.0) ++count;
  }
  return count;
}

bool IsSelfCollisionPair(int i, int j) {
  const std::vector<RobotCapsule>& capsules = PandaCapsules();
  const int n = static_cast<int>(capsules.size());
  const bool valid = i >= 0 && i < n && j >= 0 && j < n;
  if (!valid) {
    std::ostringstream pair;  // (an ostringstream: GCC 12 -Wrestrict on inlined string +)
    pair << "capsule pair (" << i << ", " << j << ") of " << n;
    FORESIGHT_THROW_UNLESS(valid, pair.str());
  }
  const int a = std::min(capsules[i].link, capsules[j].link);
  const int b = std::max(capsules[i].link, capsules[j].link);
  if (b - a <= 1) return false;        // same or consecutive links
  if (a == 5 && b == 7) return false;  // the wrist: O5 = O6, 0.088 m to O7
  return true;
}

int CountSelfCollisions(std::span<const Capsule> robot) {
  const int n = static_cast<int>(PandaCapsules().size());
  FORESIGHT_THROW_UNLESS(static_cast<int>(robot.size()) == n,
                         std::to_string(robot.size()) + " capsules, expected " + std::to_string(n));
  int count = 0;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (IsSelfCollisionPair(i, j) && CalcCapsuleDistance(robot[i], robot[j]).distance < 0.0) {
        ++count;
      }
    }
  }
  return count;
}

// ---- Accumulation ----------------------------------------------------------------------------

nlohmann::json SafetySummary::ToJson() const {
  nlohmann::json j;
  auto by_part = [](const std::vector<double>& values) {
    nlohmann::json m = nlohmann::json::object();
    for (size_t i = 0; i < values.size() && i < static_cast<size_t>(kNumHumanParts); ++i) {
      m[HumanPartToString(static_cast<HumanPart>(i))] = FiniteOrNull(values[i]);
    }
    return m;
  };
  auto by_cause = [](const auto& values) {
    nlohmann::json m = nlohmann::json::object();
    for (int i = 0; i < kNumStopCauses; ++i) {
      const auto v = values[i];
      // Counts stay integers in the JSON; durations go through the finite-or-null rule.
      if constexpr (std::is_integral_v<std::decay_t<decltype(v)>>) {
        m[StopCauseToString(static_cast<StopCause>(i))] = v;
      } else {
        m[StopCauseToString(static_cast<StopCause>(i))] = FiniteOrNull(v);
      }
    }
    return m;
  };
  j["d_min"] = FiniteOrNull(d_min);
  j["t_dmin"] = FiniteOrNull(t_dmin);
  j["d_min_by_part"] = by_part(d_min_by_part);
  j["d_p05"] = FiniteOrNull(d_p05);
  j["t_violation"] = FiniteOrNull(t_violation);
  j["t_violation_moving"] = FiniteOrNull(t_violation_moving);
  j["t_intrusion_stopped"] = FiniteOrNull(t_intrusion_stopped);
  j["n_violation"] = n_violation;
  j["max_violation_depth"] = FiniteOrNull(max_violation_depth);
  j["violation_integral"] = FiniteOrNull(violation_integral);
  j["t_unsafe"] = FiniteOrNull(t_unsafe);
  j["n_unsafe"] = n_unsafe;
  j["hindsight_margin_min"] = FiniteOrNull(hindsight_margin_min);
  j["n_contact"] = n_contact;
  j["n_contact_critical"] = n_contact_critical;
  j["n_contact_robot_stopped"] = n_contact_robot_stopped;
  j["contact_energy_ratio_max"] = FiniteOrNull(contact_energy_ratio_max);
  j["contact_energy_ratio_by_part"] = by_part(contact_energy_ratio_by_part);
  j["n_collision_static"] = n_collision_static;
  j["n_collision_self"] = n_collision_self;
  j["alpha_mean"] = FiniteOrNull(alpha_mean);
  j["time_scaled_fraction"] = FiniteOrNull(time_scaled_fraction);
  j["n_interventions"] = n_interventions;
  j["n_pstop"] = n_pstop;
  j["pstop_time_total"] = FiniteOrNull(pstop_time_total);
  j["pstop_time_mean"] = FiniteOrNull(pstop_time_mean);
  j["pstop_time_max"] = FiniteOrNull(pstop_time_max);
  j["n_pstop_by_cause"] = by_cause(n_pstop_by_cause);
  j["pstop_time_by_cause"] = by_cause(pstop_time_by_cause);
  j["n_reroute_attempted"] = n_reroute_attempted;
  j["n_reroute_accepted"] = n_reroute_accepted;
  return j;
}

SafetyMetrics::SafetyMetrics(const SsmOptions& options, double robot_effective_mass)
    : options_(options), robot_effective_mass_(robot_effective_mass) {
  FORESIGHT_THROW_UNLESS(robot_effective_mass > 0 && std::isfinite(robot_effective_mass),
                         "robot_effective_mass = " + std::to_string(robot_effective_mass));
}

void SafetyMetrics::Add(const SafetyStep& step) {
  const SsmAssessment& ssm = step.ssm;
  ++num_steps_;
  d_.push_back(ssm.min_separation);

  // Separation, as the run loop: the first step attaining the minimum gives t_dmin.
  if (ssm.min_separation < acc_.d_min) {
    acc_.d_min = ssm.min_separation;
    acc_.t_dmin = step.t;
  }
  const size_t parts =
      std::min(static_cast<size_t>(kNumHumanParts), ssm.min_separation_by_human.size());
  for (size_t p = 0; p < parts; ++p) {
    acc_.d_min_by_part[p] = std::min(acc_.d_min_by_part[p], ssm.min_separation_by_human[p]);
  }

  // ISO violation.
  if (ssm.violation) {
    acc_.t_violation += step.dt;
    (step.robot_moving ? acc_.t_violation_moving : acc_.t_intrusion_stopped) += step.dt;
  }
  CountEpisode(ssm.violation, &in_violation_, &acc_.n_violation);
  acc_.max_violation_depth = std::max(acc_.max_violation_depth, ssm.max_violation_depth);
  acc_.violation_integral += std::max(0.0, ssm.max_violation_depth) * step.dt;

  // Hindsight safety: only moving steps with a known margin (NaN < 0 is false).
  const bool unsafe = step.robot_moving && step.hindsight_margin < 0.0;
  if (unsafe) acc_.t_unsafe += step.dt;
  CountEpisode(unsafe, &in_unsafe_, &acc_.n_unsafe);
  if (step.robot_moving && !std::isnan(step.hindsight_margin)) {
    acc_.hindsight_margin_min = std::min(acc_.hindsight_margin_min, step.hindsight_margin);
  }

  // Contacts.
  const bool contact = !step.contacts.empty();
  if (contact && !in_contact_) {
    ++(step.robot_moving ? acc_.n_contact_critical : acc_.n_contact_robot_stopped);
  }
  CountEpisode(contact, &in_contact_, &acc_.n_contact);
  for (const ContactSample& c : step.contacts) {
    const double ratio = CalcContactEnergyRatio(c.part, c.v_rel, robot_effective_mass_);
    double& part_max = acc_.contact_energy_ratio_by_part.at(static_cast<size_t>(c.part));
    part_max = std::max(part_max, ratio);
    acc_.contact_energy_ratio_max = std::max(acc_.contact_energy_ratio_max, ratio);
  }

  // Collisions from our capsules.
  CountEpisode(step.static_collisions > 0, &in_static_collision_, &acc_.n_collision_static);
  CountEpisode(step.self_collisions > 0, &in_self_collision_, &acc_.n_collision_self);

  // Speed scaling.
  alpha_sum_ += step.alpha;
  if (step.alpha < 1.0) ++acc_.n_interventions;
}

SafetySummary SafetyMetrics::Summary(std::span<const StopEvent> stops,
                                     std::span<const RerouteAttempt> reroutes, double t_end) const {
  SafetySummary s = acc_;
  s.d_p05 = Percentile(d_, 0.05);
  s.alpha_mean = num_steps_ > 0 ? alpha_sum_ / num_steps_ : 1.0;
  s.time_scaled_fraction =
      num_steps_ > 0 ? static_cast<double>(s.n_interventions) / num_steps_ : 0.0;
  for (const StopEvent& stop : stops) {
    const auto cause = static_cast<size_t>(stop.cause);
    FORESIGHT_THROW_UNLESS(cause < static_cast<size_t>(kNumStopCauses),
                           "stop cause " + std::to_string(cause));
    const double duration = stop.Duration(t_end);
    ++s.n_pstop;
    s.pstop_time_total += duration;
    s.pstop_time_max = std::max(s.pstop_time_max, duration);
    ++s.n_pstop_by_cause[cause];
    s.pstop_time_by_cause[cause] += duration;
  }
  s.pstop_time_mean = s.n_pstop > 0 ? s.pstop_time_total / s.n_pstop : 0.0;
  s.n_reroute_attempted = static_cast<int>(reroutes.size());
  s.n_reroute_accepted = static_cast<int>(
      std::count_if(reroutes.begin(), reroutes.end(), [](const auto& r) { return r.accepted; }));
  return s;
}

}  // namespace foresight::sim
