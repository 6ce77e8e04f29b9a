// Implementation of foresight/sim/ssm.h.
#include "foresight/sim/ssm.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "enum_names.h"
#include "foresight/predictor/error.h"
#include "numeric.h"

namespace foresight::sim {

namespace {

// Slack for S_p(alpha v) <= d after rounding [m].
constexpr double kSeparationSlack = 1e-12;
constexpr int kBisectionIterations = 60;

using internal::FromName;
using internal::ToName;

constexpr std::array<const char*, 2> kHumanSpeedRuleNames = {"fixed", "iso13855"};
constexpr std::array<const char*, 2> kScalingLawNames = {"linear", "exact"};

// The constant term v_h T_r + C + Z_d + Z_r of S_p.
double ConstantTerm(double v_h, const SsmOptions& o) {
  return v_h * o.reaction_time + o.intrusion_distance + o.human_uncertainty + o.robot_uncertainty;
}

bool Check(bool ok, const char* name, double value, const char* requirement, std::string* error) {
  if (!ok && error != nullptr) {
    std::ostringstream out;
    out << "SsmOptions::" << name << " = " << value << "; must be " << requirement;
    *error = out.str();
  }
  return ok;
}

}  // namespace

const char* HumanSpeedRuleToString(HumanSpeedRule rule) {
  return ToName(rule, kHumanSpeedRuleNames);
}
bool StringToHumanSpeedRule(std::string_view name, HumanSpeedRule* rule) {
  return FromName(name, kHumanSpeedRuleNames, rule);
}
const char* ScalingLawToString(ScalingLaw law) { return ToName(law, kScalingLawNames); }
bool StringToScalingLaw(std::string_view name, ScalingLaw* law) {
  return FromName(name, kScalingLawNames, law);
}

bool SsmOptions::IsValid(std::string* error) const {
  auto finite_nonneg = [](double x) { return std::isfinite(x) && x >= 0.0; };
  auto finite_pos = [](double x) { return std::isfinite(x) && x > 0.0; };
  const auto rule = static_cast<size_t>(human_speed_rule);
  const auto law = static_cast<size_t>(scaling_law);
  return Check(rule < kHumanSpeedRuleNames.size(), "human_speed_rule", static_cast<double>(rule),
               "fixed or iso13855", error) &&
         Check(law < kScalingLawNames.size(), "scaling_law", static_cast<double>(law),
               "linear or exact", error) &&
         Check(finite_nonneg(human_speed), "human_speed", human_speed, ">= 0", error) &&
         Check(finite_nonneg(reaction_time), "reaction_time", reaction_time, ">= 0", error) &&
         Check(finite_pos(braking_deceleration), "braking_deceleration", braking_deceleration,
               "> 0", error) &&
         Check(finite_pos(max_stop_time), "max_stop_time", max_stop_time, "> 0", error) &&
         Check(finite_nonneg(intrusion_distance), "intrusion_distance", intrusion_distance, ">= 0",
               error) &&
         Check(finite_nonneg(human_uncertainty), "human_uncertainty", human_uncertainty, ">= 0",
               error) &&
         Check(finite_nonneg(robot_uncertainty), "robot_uncertainty", robot_uncertainty, ">= 0",
               error) &&
         Check(finite_nonneg(contact_speed_max), "contact_speed_max", contact_speed_max, ">= 0",
               error) &&
         Check(finite_pos(alpha_increase_rate), "alpha_increase_rate", alpha_increase_rate, "> 0",
               error) &&
         Check(finite_nonneg(resume_delay), "resume_delay", resume_delay, ">= 0", error) &&
         Check(finite_nonneg(resume_margin), "resume_margin", resume_margin, ">= 0", error) &&
         Check(std::isfinite(resume_alpha) && resume_alpha > 0.0 && resume_alpha <= 1.0,
               "resume_alpha", resume_alpha, "in (0, 1]", error);
}

double CalcProtectiveSeparation(double v, double v_h, const SsmOptions& options) {
  const double a_s = options.braking_deceleration;
  return v * v / (2.0 * a_s) + v * (options.reaction_time + v_h / a_s) + ConstantTerm(v_h, options);
}

double CalcProtectiveSeparation(double v, const SsmOptions& options) {
  if (options.human_speed_rule == HumanSpeedRule::kFixed) {
    return CalcProtectiveSeparation(v, options.human_speed, options);
  }
  const double fast = CalcProtectiveSeparation(v, kIso13855FastHumanSpeed, options);
  if (fast <= kIso13855MinSeparation) return fast;
  return std::max(kIso13855MinSeparation,
                  CalcProtectiveSeparation(v, kIso13855SlowHumanSpeed, options));
}

double CalcAllowedSpeed(double d, double v_h, const SsmOptions& options) {
  const double a_s = options.braking_deceleration;
  const double excess = d - ConstantTerm(v_h, options);  // D of safety.md 2.2
  if (!(excess > 0.0)) return 0.0;
  const double b = options.reaction_time + v_h / a_s;
  // a_s (sqrt(B^2 + 2D/a_s) - B), written without the cancellation for small D.
  return 2.0 * excess / (std::sqrt(b * b + 2.0 * excess / a_s) + b);
}

double CalcAllowedSpeed(double d, const SsmOptions& options) {
  if (options.human_speed_rule == HumanSpeedRule::kFixed) {
    return CalcAllowedSpeed(d, options.human_speed, options);
  }
  // The rule's S_p is continuous and non-decreasing: it equals S_p(v; 2.0) up to the speed
  // where that reaches 0.5 m and max(0.5, S_p(v; 1.6)) beyond, so below 0.5 m only the fast
  // branch can be met and from 0.5 m on the slow one decides.
  if (d < kIso13855MinSeparation) return CalcAllowedSpeed(d, kIso13855FastHumanSpeed, options);
  return CalcAllowedSpeed(d, kIso13855SlowHumanSpeed, options);
}

double MaxHumanSpeed(const SsmOptions& options) {
  return options.human_speed_rule == HumanSpeedRule::kFixed ? options.human_speed
                                                            : kIso13855FastHumanSpeed;
}

double CalcDirectedSpeed(const Eigen::Vector3d& v_W, const Eigen::Vector3d& n_W) {
  return std::max(0.0, v_W.dot(n_W));
}

bool IsSsmViolation(double d, double v_dir, const SsmOptions& options) {
  return d < CalcProtectiveSeparation(v_dir, options);
}

double CalcCurrentSpeedScale(double d, double v_nom, const SsmOptions& options) {
  if (!(v_nom > 0.0)) return 1.0;
  double alpha = 1.0;
  if (options.scaling_law == ScalingLaw::kExact) {
    alpha = std::min(1.0, CalcAllowedSpeed(d, options) / v_nom);
  } else {
    const double d_stop = CalcProtectiveSeparation(0.0, options);
    const double d_full = CalcProtectiveSeparation(v_nom, options);
    if (d_full - d_stop > 0.0) {
      alpha = std::clamp((d - d_stop) / (d_full - d_stop), 0.0, 1.0);
    } else {
      alpha = d >= d_stop ? 1.0 : 0.0;
    }
  }
  // The chord argument of safety.md 4.1 needs a convex S_p; the iso13855 rule is not convex,
  // and rounding can break the exact law by an ulp: bisect down until S_p(alpha v_nom) <= d.
  auto safe = [&](double a) {
    return CalcProtectiveSeparation(a * v_nom, options) <= d + kSeparationSlack;
  };
  if (alpha > 0.0 && !safe(alpha)) {
    if (!safe(0.0)) return 0.0;
    double lo = 0.0;
    double hi = alpha;
    for (int i = 0; i < kBisectionIterations; ++i) {
      const double mid = 0.5 * (lo + hi);
      (safe(mid) ? lo : hi) = mid;
    }
    alpha = lo;
  }
  return alpha;
}

double RateLimitSpeedScale(double alpha_prev, double alpha_target, double dt,
                           double max_increase_rate, double max_decrease_rate) {
  FORESIGHT_THROW_UNLESS(max_increase_rate >= 0.0 && max_decrease_rate >= 0.0);
  if (!(dt > 0.0)) return alpha_prev;
  if (alpha_target > alpha_prev) {
    return std::min(alpha_target, alpha_prev + max_increase_rate * dt);
  }
  return std::max(alpha_target, alpha_prev - max_decrease_rate * dt);
}

SsmAssessment AssessSsm(std::span<const Capsule> robot, std::span<const CapsuleVelocity> velocity,
                        std::span<const CapsuleVelocity> nominal_velocity,
                        std::span<const Capsule> human, const SsmOptions& options,
                        double lookahead_time) {
  FORESIGHT_THROW_UNLESS(lookahead_time >= 0.0);
  const double v_h_max = MaxHumanSpeed(options);
  FORESIGHT_THROW_UNLESS(velocity.size() == robot.size(),
                         std::to_string(velocity.size()) + " velocities for " +
                             std::to_string(robot.size()) + " robot capsules");
  FORESIGHT_THROW_UNLESS(nominal_velocity.size() == robot.size(),
                         std::to_string(nominal_velocity.size()) + " nominal velocities for " +
                             std::to_string(robot.size()) + " robot capsules");
  SsmAssessment a;
  a.min_separation = kInfinity;
  a.max_violation_depth = -kInfinity;
  a.resume_clearance = kInfinity;
  a.min_separation_by_human.assign(human.size(), kInfinity);
  for (const CapsuleVelocity& v : velocity) {
    a.max_robot_speed = std::max({a.max_robot_speed, v.v0.norm(), v.v1.norm()});
  }
  for (size_t i = 0; i < robot.size(); ++i) {
    for (size_t j = 0; j < human.size(); ++j) {
      const CapsuleDistance c = CalcCapsuleDistance(robot[i], human[j]);
      const Eigen::Vector3d n_W = UnitVectorOrZero(c.p_a, c.p_b);
      const Eigen::Vector3d v_W = velocity[i].At(c.s);
      const Eigen::Vector3d v_nom_W = nominal_velocity[i].At(c.s);
      // With the axes touching there is no direction: take the full speed (conservative).
      const bool no_direction = n_W.isZero();
      const double v_dir = no_direction ? v_W.norm() : CalcDirectedSpeed(v_W, n_W);
      const double v_nom = no_direction ? v_nom_W.norm() : CalcDirectedSpeed(v_nom_W, n_W);
      const double s_p = CalcProtectiveSeparation(v_dir, options);
      a.violation = a.violation || c.distance < s_p;
      a.max_violation_depth = std::max(a.max_violation_depth, s_p - c.distance);
      const double closing = (v_h_max + v_nom) * lookahead_time;
      a.alpha_now =
          std::min(a.alpha_now, CalcCurrentSpeedScale(c.distance - closing, v_nom, options));
      a.resume_clearance =
          std::min(a.resume_clearance,
                   c.distance - CalcProtectiveSeparation(options.resume_alpha * v_nom, options));
      a.min_separation_by_human[j] = std::min(a.min_separation_by_human[j], c.distance);
      if (c.distance < a.min_separation) {
        a.min_separation = c.distance;
        a.robot_index = static_cast<int>(i);
        a.human_index = static_cast<int>(j);
        a.p_W_robot = c.p_a;
        a.p_W_human = c.p_b;
        a.directed_speed = v_dir;
        a.protective_separation = s_p;
      }
    }
  }
  if (a.robot_index < 0) a.max_violation_depth = -kInfinity;
  return a;
}

}  // namespace foresight::sim
