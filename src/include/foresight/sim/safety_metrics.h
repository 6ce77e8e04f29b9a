// The safety metrics of a run (safety.md 7) that are not about prediction or the task: pure
// functions for hindsight safety (7.2), contact energy (7.1) and static / self collisions from
// our capsules, plus an accumulator that turns one SafetyStep per control step, the protective
// stops and the reroute attempts into a SafetySummary.
//
// Frames: every point is in the work cell's world W (z up, scene.h) [m]; speeds [m/s].
//
//   SafetyMetrics metrics(options.ssm);
//   for (each control step) metrics.Add(step);   // step.ssm = ControllerOutput::ssm, ...
//   const SafetySummary s = metrics.Summary(controller->stop_events(),
//                                           controller->reroute_attempts(), t_end);
//   summary_json["safety"] = s.ToJson();
//
// The accumulator reproduces the run loop's original definitions (d_min, t_violation,
// n_violation, max_violation_depth, violation_integral, contacts, alpha_mean,
// time_scaled_fraction, stop durations) step for step.
#pragma once

#include <Eigen/Core>
#include <array>
#include <limits>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <vector>

#include "foresight/sim/controller.h"
#include "foresight/sim/separation.h"
#include "foresight/sim/ssm.h"

namespace foresight::sim {

// ---- Hindsight safety (safety.md 7.2) --------------------------------------------------------

/// Length of the stop window of 7.2 for a robot moving at v: T_r + v / a_s [s]. The caller
/// samples the true human capsules at times in [t, t + this] for CalcHindsightMargin.
/// @param[in] v commanded directed robot speed [m/s], >= 0
double CalcHindsightWindow(double v, const SsmOptions& options);

/// The distance the robot may still cover, plus its uncertainty, if a stop is commanded now
/// at speed v: v T_r + v^2 / (2 a_s) + Z_r [m] (the right-hand side of 7.2's unsafe test).
double CalcHindsightStopDistance(double v, const SsmOptions& options);

/// Hindsight safety margin of one control step in safety.md 7.2's literal form (the run uses
/// the executed-stop form below; this is its special case of one speed and a constant a_s):
///   d_true - (v T_r + v^2 / (2 a_s) + Z_r),
/// with d_true the minimum signed capsule distance over every robot capsule now and every true
/// human capsule at every sampled time of the stop window. The step is unsafe when the margin
/// is < 0: even a stop commanded now would reach a place the person actually occupies.
/// @param[in] robot_now robot capsules at t, in W
/// @param[in] v commanded directed robot speed [m/s], >= 0 and finite
/// @param[in] true_window each entry the true human capsules (kNumHumanParts, from the
///   recording, which no controller sees) at one time in [t, t + CalcHindsightWindow(v)], in W
/// @returns the margin [m]; +infinity if robot_now or every window entry is empty
/// @throws std::invalid_argument if v is negative or not finite
double CalcHindsightMargin(std::span<const Capsule> robot_now, double v,
                           std::span<const std::vector<Capsule>> true_window,
                           const SsmOptions& options);

/// The same with the robot's executed stop instead of ISO's a_s fallback (the stop the
/// predictive check of plan_check.h assumes, so the two agree on what "safe" means):
///   min over pairs of  d_pair - v_i (T_r + T_s / 2) - Z_r,
/// v_i the speed of robot capsule i (its faster end point: the conservative reading of 7.2's
/// speed, as the plan check uses it), T_s the stop time of the category-2 braking the
/// trajectory executes (alpha falls linearly, so a point covers v T_s / 2). The window is
/// [t, t + T_r + T_s].
/// @param[in] velocity (robot_now.size()) current end-point velocities [m/s]
/// @param[in] stop_time T_s [s], >= 0
double CalcHindsightMargin(std::span<const Capsule> robot_now,
                           std::span<const CapsuleVelocity> velocity, double stop_time,
                           std::span<const std::vector<Capsule>> true_window,
                           const SsmOptions& options);

// ---- Contact energy (safety.md 7.1) ----------------------------------------------------------

/// The body regions of the ISO/TS 15066 Annex A table in safety.md 7.1.
enum class BodyRegion {
  kSkullForehead,
  kFace,
  kNeck,
  kBackShoulders,
  kChest,
  kAbdomen,
  kPelvis,
  kUpperArmElbow,
  kLowerArmWrist,
  kHandFingers,
  kThighKnee,
  kLowerLeg,
};
inline constexpr int kNumBodyRegions = 12;
/// "skull_forehead", "face", "neck", "back_shoulders", "chest", "abdomen", "pelvis",
/// "upper_arm_elbow", "lower_arm_wrist", "hand_fingers", "thigh_knee", "lower_leg".
const char* BodyRegionToString(BodyRegion region);

/// One row of the 7.1 table.
struct BodyRegionLimits {
  double force = 0.0;       ///< F, quasi-static force limit [N]; the transient limit is 2 F
  double stiffness = 0.0;   ///< k, effective spring constant [N/m] (the table's N/mm x 1000)
  double human_mass = 0.0;  ///< m_H, effective mass of the body region [kg]
  /// Contact here is never acceptable regardless of energy (skull and face: safety.md 7.1's
  /// conservative reading).
  bool never_acceptable = false;
};
/// The 7.1 row of a region. @throws std::invalid_argument for a value outside the enum
const BodyRegionLimits& GetBodyRegionLimits(BodyRegion region);

/// The region a body part's contact is judged by (7.1): head -> face, torso -> chest, upper
/// arm -> upper arm/elbow, forearm -> lower arm/wrist, hand -> hand/fingers, thigh ->
/// thigh/knee, shank and foot -> lower leg (the table has no foot row; lower leg is the
/// stricter neighbour).
BodyRegion BodyRegionOfPart(HumanPart part);

/// Reduced mass mu = 1 / (1/m_H + 1/m_R) [kg] of a two-body collision.
double CalcReducedMass(double human_mass, double robot_mass);
/// E_max = F_T^2 / (2 k) with F_T = 2 F [J]: the transferable energy limit of a region.
double CalcMaxContactEnergy(BodyRegion region);
/// v_rel,max = F_T / sqrt(mu k) [m/s]: the relative speed at which E = E_max, for robot
/// effective mass m_R [kg]. Defined (finite) also for the never-acceptable regions.
double CalcMaxRelativeSpeed(BodyRegion region, double robot_effective_mass);

/// E / E_max(region of part) with E = 1/2 mu v_rel^2 (7.1), i.e. (v_rel / v_rel,max)^2; a
/// contact is within the limit when the ratio is <= 1. Head contacts (region face) are never
/// acceptable: the ratio is +infinity for any v_rel > 0 (0 only at v_rel = 0).
/// @param[in] v_rel relative speed of robot and body part at the contact [m/s]; its magnitude
///   is used
/// @param[in] robot_effective_mass m_R [kg], > 0 (PandaEffectiveMass() for our robot)
/// @throws std::invalid_argument if v_rel is not finite or m_R is not > 0
double CalcContactEnergyRatio(HumanPart part, double v_rel, double robot_effective_mass);

/// m_R = M/2 + m_L of 7.1 for our Panda from Panda(): M the sum of link masses 1..7 (all of
/// them move), m_L the hand (no payload): 16.08 / 2 + 0.73 = 8.77 kg.
double PandaEffectiveMass();

/// One robot-human contact of a control step.
struct ContactSample {
  HumanPart part = HumanPart::kTorso;  ///< the body part touched
  double v_rel = 0.0;                  ///< relative speed at the contact point [m/s]
};

// ---- Static and self collisions from our capsules --------------------------------------------
// MuJoCo does not generate robot-world or robot-robot contacts in the work cell (scene.h's
// collision bits), so these are computed from the capsules.

/// An axis-aligned box in W.
struct AxisAlignedBox {
  Eigen::Vector3d min_W = Eigen::Vector3d::Zero();  ///< lower corner [m]
  Eigen::Vector3d max_W = Eigen::Vector3d::Zero();  ///< upper corner [m], >= min_W
};

/// The table as one solid box from the floor to its top (scene.h): x in [-0.6, 0.6],
/// y in [-0.45, 0.45], z in [0, kTableHeight].
AxisAlignedBox TableBox();

/// Closest points of a segment and a box.
struct SegmentBoxClosestPoints {
  double s = 0.0;  ///< parameter on the segment in [0, 1]: p_segment = p0 + s (p1 - p0)
  Eigen::Vector3d p_segment = Eigen::Vector3d::Zero();  ///< closest segment point, in W [m]
  Eigen::Vector3d p_box = Eigen::Vector3d::Zero();      ///< closest box point, in W [m]
  double distance = 0.0;  ///< |p_segment - p_box| [m]; 0 when the segment touches the box
};

/// Exact closest points of segment p0-p1 and a solid box: the squared distance to a box is
/// convex and piecewise quadratic along the segment, with pieces split where the segment
/// crosses a face plane, so each piece is minimised in closed form. A degenerate segment is a
/// point. Where the closest pair is not unique (segment inside or parallel to a face) one of
/// them is returned.
SegmentBoxClosestPoints CalcSegmentBoxClosestPoints(const Eigen::Vector3d& p0,
                                                    const Eigen::Vector3d& p1,
                                                    const AxisAlignedBox& box);

/// Capsule-box distance: segment-box distance - radius [m]. Negative = overlap; it is not a
/// penetration depth once the axis enters the box (it saturates at -radius there).
double CalcCapsuleBoxDistance(const Capsule& capsule, const AxisAlignedBox& box);

/// Number of robot capsules, other than "link0" and "link1" (the base and the column that stand
/// on the table by design), that overlap TableBox() (CalcCapsuleBoxDistance < 0).
/// @param[in] robot robot capsules in W
/// @param[in] names (robot.size()) their PandaCapsules() names
/// @throws std::invalid_argument if the sizes differ
int CountStaticCollisions(std::span<const Capsule> robot, std::span<const std::string> names);

/// True if the pair (i, j) of PandaCapsules() is checked for self collision. Not checked:
/// capsules of the same link or of consecutive links (they meet at a joint), and links 5 and 7,
/// which meet at the wrist (O5 = O6 and the 0.088 m offset to O7 is less than their radii
/// 0.065 + 0.06 m, so they overlap in every pose). With this rule the Panda has no self
/// collision at q_ready nor within +-0.4 rad of it; folds (wrist flexed onto the forearm,
/// elbow folded until the hand reaches the column) do collide.
/// @throws std::invalid_argument if i or j is not an index into PandaCapsules()
bool IsSelfCollisionPair(int i, int j);

/// Number of pairs (i < j) with IsSelfCollisionPair(i, j) whose signed capsule distance is < 0.
/// @param[in] robot (PandaCapsules().size()) robot capsules in PandaCapsules() order, in W
/// @throws std::invalid_argument on another size
int CountSelfCollisions(std::span<const Capsule> robot);

// ---- Per-run accumulation --------------------------------------------------------------------

/// What the metrics need of one control step.
struct SafetyStep {
  double t = 0.0;     ///< simulation time of the step [s]
  double dt = 0.0;    ///< control period the step stands for [s]
  SsmAssessment ssm;  ///< the ISO assessment of the step (ControllerOutput::ssm)
  /// The robot's commanded link speed (path speed x the plan's link speeds, safety.md 7.2's
  /// "commanded") > contact_speed_max: splits violation time into moving / stopped, gates
  /// hindsight safety and makes a contact critical. Not the measured speed: a robot held still
  /// that the person walks into is pushed by the contact, and that is not the robot moving.
  bool robot_moving = false;
  double alpha = 1.0;  ///< path speed applied in the step (Trajectory::Advance's result)
  /// CalcHindsightMargin of the step [m]; NaN when the robot does not move (or the true future
  /// is not known). Only moving steps with a non-NaN margin enter t_unsafe and the minimum.
  double hindsight_margin = std::numeric_limits<double>::quiet_NaN();
  /// This step's robot-human contacts; the step is "in contact" iff non-empty.
  std::vector<ContactSample> contacts;
  int static_collisions = 0;  ///< CountStaticCollisions of the step
  int self_collisions = 0;    ///< CountSelfCollisions of the step
};

/// The safety metrics of safety.md 7 that are not about prediction or the task. An "episode"
/// is a maximal run of consecutive steps with the condition (counted at its rising edge).
/// Defaults are the values of a run without steps, stops or reroutes.
struct SafetySummary {
  // Separation.
  double d_min = std::numeric_limits<double>::infinity();  ///< min over steps of d [m]
  double t_dmin = 0.0;  ///< time of the first step attaining d_min [s]
  /// (kNumHumanParts) min over steps of each part's separation [m]
  std::vector<double> d_min_by_part =
      std::vector<double>(kNumHumanParts, std::numeric_limits<double>::infinity());
  /// 5th percentile of d over steps (linear interpolation between order statistics at rank
  /// 0.05 (n - 1), as numpy's default) [m]
  double d_p05 = std::numeric_limits<double>::infinity();
  // ISO violation (2.4).
  double t_violation = 0.0;          ///< time with ssm.violation [s]
  double t_violation_moving = 0.0;   ///< of that, with robot_moving [s]
  double t_intrusion_stopped = 0.0;  ///< of that, without (t_violation = sum of the two) [s]
  int n_violation = 0;               ///< violation episodes
  /// max over steps of ssm.max_violation_depth (max S_p - d) [m]; < 0: never violated
  double max_violation_depth = -std::numeric_limits<double>::infinity();
  double violation_integral = 0.0;  ///< sum of max(0, max_violation_depth) dt [m s]
  // Hindsight safety (7.2).
  double t_unsafe = 0.0;  ///< time of moving steps with hindsight_margin < 0 [s]
  int n_unsafe = 0;       ///< unsafe episodes
  /// min hindsight margin over moving steps [m]; +infinity if there were none
  double hindsight_margin_min = std::numeric_limits<double>::infinity();
  // Contacts (7.1).
  int n_contact = 0;  ///< contact episodes
  /// of those, with robot_moving at the rising edge
  int n_contact_critical = 0;
  /// the others: the robot's commanded speed at or below contact_speed_max when the contact
  /// began (the person reached a stopped or holding robot, which SSM allows)
  int n_contact_robot_stopped = 0;
  /// max over every contact sample of CalcContactEnergyRatio; 0 without contacts, +infinity
  /// after a moving head contact
  double contact_energy_ratio_max = 0.0;
  /// (kNumHumanParts) the same per part; 0 where no contact
  std::vector<double> contact_energy_ratio_by_part = std::vector<double>(kNumHumanParts, 0.0);
  // Collisions from our capsules.
  int n_collision_static = 0;  ///< episodes with static_collisions > 0
  int n_collision_self = 0;    ///< episodes with self_collisions > 0
  // Speed scaling.
  double alpha_mean = 1.0;            ///< mean applied alpha over steps (1 without steps)
  double time_scaled_fraction = 0.0;  ///< fraction of steps with alpha < 1
  int n_interventions = 0;            ///< steps with alpha < 1 (stopped ones included)
  // Protective stops (6); durations StopEvent::Duration(t_end) [s].
  int n_pstop = 0;
  double pstop_time_total = 0.0, pstop_time_mean = 0.0, pstop_time_max = 0.0;
  std::array<int, kNumStopCauses> n_pstop_by_cause{};        ///< indexed by StopCause
  std::array<double, kNumStopCauses> pstop_time_by_cause{};  ///< [s], indexed by StopCause
  // Reroutes (5).
  int n_reroute_attempted = 0;
  int n_reroute_accepted = 0;

  /// One key per field, named as the field; per-part maps keyed by HumanPartToString, per-cause
  /// maps by StopCauseToString; non-finite numbers (e.g. d_min without a person, an infinite
  /// head-contact ratio) are null.
  nlohmann::json ToJson() const;
};

/// Accumulates SafetySteps; O(1) per step except d, which is kept (one double per step) for
/// the percentile.
class SafetyMetrics {
 public:
  /// @param[in] options the SSM constants of the run (contact_speed_max is used)
  /// @param[in] robot_effective_mass m_R for the contact energy [kg], > 0
  /// @throws std::invalid_argument if robot_effective_mass is not > 0
  explicit SafetyMetrics(const SsmOptions& options,
                         double robot_effective_mass = PandaEffectiveMass());

  /// Adds one control step (in time order).
  void Add(const SafetyStep& step);

  /// The summary of the steps so far.
  /// @param[in] stops every protective stop of the run (SafetyController::stop_events())
  /// @param[in] reroutes every reroute attempt (SafetyController::reroute_attempts())
  /// @param[in] t_end simulated time reached [s]; ends stops that are still open
  SafetySummary Summary(std::span<const StopEvent> stops, std::span<const RerouteAttempt> reroutes,
                        double t_end) const;

  int num_steps() const { return num_steps_; }

 private:
  SsmOptions options_;
  double robot_effective_mass_;
  SafetySummary acc_;  // the step-wise fields, accumulated
  std::vector<double> d_;
  int num_steps_ = 0;
  double alpha_sum_ = 0.0;
  bool in_violation_ = false, in_unsafe_ = false, in_contact_ = false;
  bool in_static_collision_ = false, in_self_collision_ = false;
};

}  // namespace foresight::sim
