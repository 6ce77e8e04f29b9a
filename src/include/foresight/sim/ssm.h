// ISO/TS 15066 speed and separation monitoring (SSM, safety.md 2), the speed scaling law
// (safety.md 4.1) and the rate limit of 4.3: pure formulas, no state.
//
// With constant braking deceleration a_s, the protective separation distance for a directed
// robot speed v [m/s] and a human speed v_h is (safety.md 2.2)
//
//   S_p(v) = v^2 / (2 a_s) + v (T_r + v_h / a_s) + (v_h T_r + C + Z_d + Z_r),
//
// and the largest admissible speed at separation d is
//   v_allow(d) = a_s (sqrt(B^2 + 2 D / a_s) - B),  B = T_r + v_h / a_s,  D = d - S_p(0),
// (0 when D <= 0). Under the `iso13855` human-speed rule S_p uses v_h = 2.0 m/s, and if that
// exceeds 0.5 m, v_h = 1.6 m/s floored at 0.5 m.
//
// The controllers that use these formulas are in controller.h.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "foresight/sim/separation.h"

namespace foresight::sim {

/// How v_h is chosen (safety.md 2.3).
enum class HumanSpeedRule {
  kFixed,     ///< v_h = SsmOptions::human_speed
  kIso13855,  ///< 2.0 m/s; if S_p > 0.5 m then 1.6 m/s with S_p floored at 0.5 m
};
const char* HumanSpeedRuleToString(HumanSpeedRule rule);  ///< "fixed", "iso13855"
bool StringToHumanSpeedRule(std::string_view name, HumanSpeedRule* rule);

/// The current-state speed scaling law (safety.md 4.1).
enum class ScalingLaw {
  kLinear,  ///< alpha = clamp((d - S_p(0)) / (S_p(v_nom) - S_p(0)), 0, 1)
  kExact,   ///< alpha = min(1, v_allow(d) / v_nom)
};
const char* ScalingLawToString(ScalingLaw law);  ///< "linear", "exact"
bool StringToScalingLaw(std::string_view name, ScalingLaw* law);

/// SSM constants with the defaults of safety.md 2.3, 4.3 and 6. Field names are the scenario's
/// YAML keys (controller section); the spec's symbol is given in brackets.
struct SsmOptions {
  HumanSpeedRule human_speed_rule = HumanSpeedRule::kIso13855;
  double human_speed = 1.6;           ///< [v_h] used by rule `fixed` [m/s]
  double reaction_time = 0.15;        ///< [T_r] [s]
  double braking_deceleration = 2.5;  ///< [a_s] Cartesian, of the executed stop [m/s^2]
  double max_stop_time = 0.2;         ///< [T_s_max] a longer stop is logged [s]
  double intrusion_distance = 0.0;    ///< [C] 0 with the full skeleton tracked [m]
  double human_uncertainty = 0.02;    ///< [Z_d] human position uncertainty [m]
  double robot_uncertainty = 0.02;    ///< [Z_r] robot position uncertainty [m]
  double contact_speed_max = 0.01;    ///< [v_contact_max] critical-contact robot speed [m/s]
  ScalingLaw scaling_law = ScalingLaw::kLinear;
  double alpha_increase_rate = 0.5;  ///< max d(alpha)/dt when speeding up (4.3) [1/s]
  double resume_delay = 0.3;         ///< resume condition must hold this long (6) [s]
  double resume_margin = 0.05;       ///< hysteresis: d >= S_p(v_resume) + margin (6) [m]
  double resume_alpha = 0.3;         ///< v_resume = resume_alpha * v_nom (6) [-]
  /// False with *error like "SsmOptions::reaction_time = -1; must be >= 0".
  bool IsValid(std::string* error) const;
};

/// The ISO 13855 human speeds and the 0.5 m floor of rule `iso13855`.
inline constexpr double kIso13855FastHumanSpeed = 2.0;  // m/s
inline constexpr double kIso13855SlowHumanSpeed = 1.6;  // m/s
inline constexpr double kIso13855MinSeparation = 0.5;   // m

/// S_p(v) of safety.md 2.2 for a given v_h (no rule applied).
/// @param[in] v directed robot speed [m/s], >= 0; @param[in] v_h human speed [m/s], >= 0
double CalcProtectiveSeparation(double v, double v_h, const SsmOptions& options);
/// S_p(v) with v_h chosen by options.human_speed_rule (2.3). Continuous and non-decreasing in v.
double CalcProtectiveSeparation(double v, const SsmOptions& options);
/// v_allow(d) for a given v_h: the largest v >= 0 with S_p(v, v_h) <= d; 0 if S_p(0) > d.
double CalcAllowedSpeed(double d, double v_h, const SsmOptions& options);
/// v_allow(d) under options.human_speed_rule: the largest v with CalcProtectiveSeparation(v) <= d.
double CalcAllowedSpeed(double d, const SsmOptions& options);

/// The directed speed of safety.md 2.1: max(0, v_W . n_W), with n_W the unit vector from the
/// robot point toward the human point [m/s].
double CalcDirectedSpeed(const Eigen::Vector3d& v_W, const Eigen::Vector3d& n_W);

/// The violation predicate of safety.md 2.4: d < S_p(v_dir).
bool IsSsmViolation(double d, double v_dir, const SsmOptions& options);

/// alpha_now of safety.md 4.1 for one pair: d its separation [m], v_nom its directed speed at
/// alpha = 1 [m/s]. 1 if v_nom <= 0. Under rule iso13855 (not convex) alpha is bisected down
/// until S_p(alpha v_nom) <= d. Always in [0, 1].
double CalcCurrentSpeedScale(double d, double v_nom, const SsmOptions& options);

/// One rate-limited step of safety.md 4.3: moves alpha_prev toward alpha_target by at most
/// max_increase_rate * dt up and max_decrease_rate * dt down (rates [1/s], may be +infinity).
double RateLimitSpeedScale(double alpha_prev, double alpha_target, double dt,
                           double max_increase_rate, double max_decrease_rate);

/// Velocities of a capsule's segment end points, in W [m/s]. For a rigid link the velocity of
/// any point of the segment is the linear interpolation of v0 and v1 (exact for rigid motion).
struct CapsuleVelocity {
  Eigen::Vector3d v0 = Eigen::Vector3d::Zero();
  Eigen::Vector3d v1 = Eigen::Vector3d::Zero();
  /// Velocity of the point at parameter s in [0, 1] [m/s].
  Eigen::Vector3d At(double s) const { return (1.0 - s) * v0 + s * v1; }
};

/// The pairwise SSM check of one step over every robot x human pair (safety.md 2.4, 4.1).
struct SsmAssessment {
  // The closest pair.
  double min_separation = 0.0;                          ///< d [m]; +infinity without capsules
  int robot_index = -1;                                 ///< robot capsule of the closest pair
  int human_index = -1;                                 ///< human capsule of the closest pair
  Eigen::Vector3d p_W_robot = Eigen::Vector3d::Zero();  ///< closest robot axis point [m]
  Eigen::Vector3d p_W_human = Eigen::Vector3d::Zero();  ///< closest human axis point [m]
  double directed_speed = 0.0;         ///< v_dir of the closest pair, current velocities [m/s]
  double protective_separation = 0.0;  ///< S_p(v_dir) of the closest pair (ISO) [m]
  // Over all pairs.
  bool violation = false;  ///< some pair has d < S_p(v_dir)
  /// max over pairs of S_p - d [m] (negative: the smallest margin)
  double max_violation_depth = 0.0;
  double max_robot_speed = 0.0;  ///< max end-point speed over robot capsules, current [m/s]
  /// min over pairs of alpha_now (4.1) from the nominal (alpha = 1) velocities
  double alpha_now = 1.0;
  /// min over pairs of d - S_p(resume_alpha * v_nom) [m]: the resume test of safety.md 6 is
  /// resume_clearance >= resume_margin (+infinity without pairs)
  double resume_clearance = 0.0;
  /// (human.size()) min distance of each human capsule to the robot [m]
  std::vector<double> min_separation_by_human;
};

/// Evaluates every robot x human pair.
/// @param[in] robot robot capsules in W
/// @param[in] velocity current end-point velocities of each robot capsule (robot.size()) [m/s]
/// @param[in] nominal_velocity the same at path speed alpha = 1, i.e. d(end points)/ds
/// @param[in] human human capsules (body parts) in W
/// @param[in] lookahead_time alpha_now is computed for the separation left after this time
///   [s] with the human at its maximum rule speed and the robot at v_nom closing in:
///   d - (v_h,max + v_nom) lookahead_time. A controller passes its control period, so the
///   speed it commands now is still SSM-safe when checked at the next step; 0 gives the plain
///   alpha_now of safety.md 4.1.
/// @throws std::invalid_argument on a size mismatch
SsmAssessment AssessSsm(std::span<const Capsule> robot, std::span<const CapsuleVelocity> velocity,
                        std::span<const CapsuleVelocity> nominal_velocity,
                        std::span<const Capsule> human, const SsmOptions& options,
                        double lookahead_time = 0.0);

/// The largest human speed options.human_speed_rule can assume [m/s] (2.0 for iso13855).
double MaxHumanSpeed(const SsmOptions& options);

}  // namespace foresight::sim
