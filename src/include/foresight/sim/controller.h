// The safety controllers (safety.md 4-6): every control step they turn the robot's state and
// plan and what is known of the person into a path-speed factor alpha, a state, protective
// stops and reroutes. The ISO formulas they use are in ssm.h; the check of a re-timed plan
// against predicted regions (safety.md 3.4) in plan_check.h.
//
// Modes (`controller.mode`):
//   none               alpha = 1; the ISO check still feeds the metrics
//   reactive           ISO SSM on the current geometry (alpha_now of 4.1)
//   constant_velocity, gp, oracle
//                      predictive: alpha = min(alpha_guard, alpha_pred) (4.3), one code path;
//                      they differ only in the regions the run loop puts into
//                      HumanOccupancy::predicted (a constant-velocity extrapolation, the GP
//                      forecast, or the recording's true future)
//
// A controller sees the robot as capsules with end-point velocities plus a PlanPreview of its
// plan, and the person only through HumanOccupancy:
//
//   auto controller = MakeSafetyController(options);
//   ControllerOutput out = controller->Update(input);   // out.alpha -> Trajectory::Advance
//   if (out.reroute) trajectory.ReplaceCurrentSegment(*out.reroute);
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "foresight/sim/robot_plan.h"
#include "foresight/sim/separation.h"
#include "foresight/sim/ssm.h"

namespace foresight::sim {

/// Which controller runs.
enum class ControllerMode { kNone, kReactive, kConstantVelocity, kGp, kOracle };
/// "none", "reactive", "constant_velocity", "gp", "oracle".
const char* ControllerModeToString(ControllerMode mode);
bool StringToControllerMode(std::string_view name, ControllerMode* mode);
/// True for constant_velocity, gp and oracle: the modes that act on predicted regions.
bool IsPredictiveMode(ControllerMode mode);

/// The states of safety.md 5. PROTECTIVE_STOP is the controlled braking after a trigger; HOLD
/// the standstill that follows it until the resume condition of safety.md 6 is met.
enum class ControllerState { kNominal, kScaled, kRerouting, kProtectiveStop, kHold };
/// "NOMINAL", "SCALED", "REROUTING", "PROTECTIVE_STOP", "HOLD".
const char* ControllerStateToString(ControllerState state);
bool StringToControllerState(std::string_view name, ControllerState* state);
/// True in PROTECTIVE_STOP and HOLD.
inline bool IsStopped(ControllerState state) {
  return state == ControllerState::kProtectiveStop || state == ControllerState::kHold;
}

/// Why a protective stop was triggered (safety.md 6; CONTROLLER_FAULT is ours: an exception,
/// NaN or infinity inside a controller).
enum class StopCause {
  kCurrentViolation,
  kPredictedNoAlternative,
  kPredictionStale,
  kContact,
  kControllerFault,
};
inline constexpr int kNumStopCauses = 5;
/// "CURRENT_VIOLATION", "PREDICTED_NO_ALTERNATIVE", "PREDICTION_STALE", "CONTACT",
/// "CONTROLLER_FAULT".
const char* StopCauseToString(StopCause cause);

/// Options of the predictive modes (safety.md 3.3, 3.4, 4.2, 4.3, 5). YAML keys of the
/// controller section equal the field names.
struct PredictiveOptions {
  /// How far ahead the re-timed plan is checked against the regions (3.4) [s], (0, 2]. The
  /// check is repeated every control step, so safety needs only that the robot can still stop
  /// safely at the next forecast updates; each sample's stop window already reaches T_r + T_s
  /// + the hold (up to about 0.8 s) past it. A longer look-ahead slows the robot earlier, but with
  /// today's regions (0.45 m at 1 s for a standing person, 0.9 m for a walker) it holds the robot
  /// for good: over the shipped scenarios gp completes 0 cycles at 1.0 s and 1 at 0.08 s, with
  /// slowdowns 4.6 / never moved / 773 at 1.0 s against 2.0 / 15 / 23 at 0.08 s (README).
  /// Default: two forecast updates (0.08 s).
  double check_horizon = 0.08;
  /// How long each stop window of 3.4 stays open past the robot's standstill [s], [0, 2].
  /// safety.md 3.4's window ends at standstill (0): a stopped robot is what SSM allows the person
  /// to approach (its time counts as t_intrusion_stopped, not as unsafe). Holding the window open
  /// for the resume delay (0.3 s) keeps a robot from stopping where a region arrives a moment
  /// later, but it also reaches 0.3 s further into the forecast: beside a standing person it
  /// held the robot for good (shared_table's slowdown 22 against 2.3 with 0; README).
  double stop_hold = 0.0;
  /// True: alpha = min(ISO alpha_now, alpha_pred) (ISO compliance plus anticipation, 4.3).
  bool iso_floor = false;
  /// True: a sample that fails 3.4 still passes if, for each region it fails on, the robot's
  /// stop from there would end no nearer to that region than its stop from now
  /// (PlanCheckOptions::leave_regions), so that a robot a region has reached may leave it. Off
  /// by default: it lowers gp's slowdown (shipped scenarios 4.84 to 3.34) at no gain in cycles,
  /// and the robot then moves within the isotropic stopping reach of 7.2, which the hindsight
  /// metric counts (oracle's t_unsafe on the evaluation set 0 to 0.23 s per run; README).
  bool leave_regions = false;
  /// A forecast whose newest observation is older than this, counted in whole frames of
  /// step_dt, is stale (3.3: 2 frames) [s]. The time since the current frame began does not
  /// count: with a sensing latency of 2 frames the observation is 0.08-0.11 s old at the control
  /// steps, 2 frames, not stale; one dropped frame more makes it so.
  double max_prediction_age = 0.08;
  // Reroute (safety.md 5).
  bool reroute = true;         ///< try detours at all
  double reroute_alpha = 0.3;  ///< try when alpha_pred < this ...
  double reroute_delay = 0.2;  ///< ... for at least this long [s]
  /// ... or as soon as the plan is slowed (alpha_pred < 1) and the conflict is expected to
  /// last longer than this (5's second trigger) [s], (0, 2]: the conflict's expected duration
  /// is the first delay, in forecast steps up to this, after which the plan from the robot's
  /// current state would pass 3.4 at reroute_min_alpha (CalcConflictClearTime).
  double reroute_clear_time = 1.0;
  double reroute_min_alpha = 0.6;     ///< a detour must pass 3.4 at alpha >= this
  double reroute_min_gain = 0.1;      ///< and finish >= 10 % sooner than waiting
  double reroute_min_interval = 1.0;  ///< at most one accepted reroute per this [s]
  int reroute_max_candidates = 3;     ///< candidates per conflict, [1, 3]
  double reroute_lift = 0.15;         ///< via point lifted by this [m]
  double reroute_shift = 0.2;         ///< or shifted sideways by this, away from the person [m]
  /// False with *error like "PredictiveOptions::check_horizon = 3; must be in (0, 2]".
  bool IsValid(std::string* error) const;
};

/// Options of every controller.
struct ControllerOptions {
  ControllerMode mode = ControllerMode::kReactive;
  SsmOptions ssm;
  HumanBodyOptions body;  ///< radii of the human capsules the controller builds regions from
  PredictiveOptions predictive;
  bool IsValid(std::string* error) const;
};

/// What a controller knows of the human at one control step (architecture.md: the controller
/// sees the predictor only through this). Frames: W, [m].
struct HumanOccupancy {
  double t_observed = 0.0;  ///< time of the newest observation used [s]
  /// (kNumHumanParts) body-part capsules of the observed (k = 0) pose in HumanPart order;
  /// already sized with the body radii.
  std::vector<Capsule> current;
  /// Forecast regions (prediction.h CalcPredictedRegions), empty when there is no forecast:
  /// predicted[k - 1] holds the kNumHumanParts part regions (radius rho of safety.md 3.2) at
  /// t_observed + k * step_dt. A predictive controller treats empty as missing (never as "no
  /// human") and falls back to the reactive law.
  std::vector<std::vector<Capsule>> predicted;
  double step_dt = 0.04;  ///< [s]
  /// The forecaster failed at its last update (an exception or non-finite output): a
  /// predictive controller stops (PREDICTION_STALE) instead of trusting old regions.
  bool forecast_failed = false;
  std::string forecast_error;  ///< why, for the log
};

/// The robot at one control step, as the controller sees it (W, [m], [m/s]).
struct RobotSafetyInput {
  std::vector<Capsule> capsules;           ///< robot capsules at the current state
  std::vector<std::string> capsule_names;  ///< (capsules.size() or empty) names for logs
  /// (capsules.size()) current end-point velocities [m/s]
  std::vector<CapsuleVelocity> velocity;
  /// (capsules.size()) end-point velocities at path speed 1 along the plan [m/s]
  std::vector<CapsuleVelocity> nominal_velocity;
  double alpha = 1.0;  ///< path speed the trajectory applied in the last step
  /// Fastest admissible decrease of alpha from the stop model [1/s] (Trajectory::
  /// CalcMaxSpeedScaleDecreaseRate); +infinity at rest.
  double max_alpha_decrease_rate = std::numeric_limits<double>::infinity();
  bool human_contact = false;  ///< a robot-human contact is detected now (MuJoCo contacts)
  /// The plan (required by the predictive modes; none and reactive ignore it).
  const PlanPreview* plan = nullptr;
};

/// Input of one control step.
struct ControllerInput {
  double t = 0.0;   ///< simulation time [s]
  double dt = 0.0;  ///< time since the previous step [s], > 0
  RobotSafetyInput robot;
  HumanOccupancy human;
};

/// One reroute attempt (safety.md 5), logged whatever its outcome.
struct RerouteAttempt {
  double t = 0.0;                                   ///< [s]
  std::string kind;                                 ///< "lift", "shift", "lift_shift"
  Eigen::Vector3d via_W = Eigen::Vector3d::Zero();  ///< the TCP via point [m]
  bool accepted = false;
  /// "accepted", or why not: "ik_failed", "joint_limits", "static_obstacle", "toward_person",
  /// "conflict" (fails 3.4 at reroute_min_alpha), "no_gain" (not 10 % faster than waiting).
  std::string outcome;
  double alpha = 0.0;          ///< the largest candidate alpha at which it passes 3.4
  double t_finish = 0.0;       ///< its estimated time to the goal waypoint [s]
  double t_finish_wait = 0.0;  ///< waiting-then-continuing's [s]
};

/// Output of one control step; `ssm` is computed in every mode (safety.md 2.4: the
/// ISO-conservative check always feeds the metrics).
struct ControllerOutput {
  double alpha = 1.0;         ///< rate-limited command for Trajectory::Advance, in [0, 1]
  double alpha_target = 1.0;  ///< before rate limiting
  double alpha_now = 1.0;     ///< ISO current-state factor (4.1)
  double alpha_guard = 1.0;   ///< alpha_now with v_h = 0 (4.3); 1 in none / reactive
  double alpha_pred = 1.0;    ///< prediction factor (4.2); 1 without a prediction
  /// Time from now to the first predicted conflict of the plan at its current speed (3.4)
  /// [s]; +infinity when none within the check horizon (or no prediction is used).
  double t_c = std::numeric_limits<double>::infinity();
  ControllerState state = ControllerState::kNominal;
  bool stop_triggered = false;  ///< a protective stop started in this step
  bool resumed = false;         ///< the robot was released from HOLD in this step
  /// This step used the reactive law because the forecast was stale, missing or failed.
  bool fallback = false;
  std::string fallback_reason;  ///< "stale", "missing", "failed: ...", "fault: ..."
  /// Accepted detour: TCP via points solved to joint space, for
  /// Trajectory::ReplaceCurrentSegment in this step.
  std::optional<std::vector<Eigen::VectorXd>> reroute;
  std::vector<RerouteAttempt> reroute_attempts;  ///< attempts made in this step
  /// The union regions of the first conflicting stop window of the checked plan (for the
  /// video); empty without a conflict.
  std::vector<Capsule> regions_used;
  SsmAssessment ssm;  ///< ISO (v_h of the rule) on the current geometry
};

/// One protective stop (safety.md 6). Times in simulation time [s].
struct StopEvent {
  double t_trigger = 0.0;
  StopCause cause = StopCause::kCurrentViolation;
  double separation = 0.0;             ///< d at trigger [m]
  double protective_separation = 0.0;  ///< S_p at trigger [m]
  double robot_speed = 0.0;            ///< max robot end-point speed at trigger [m/s]
  std::optional<double> t_standstill;  ///< when alpha reached 0
  /// Upper bound of the braking distance: integral of the max end-point speed from trigger to
  /// standstill [m].
  double braking_distance = 0.0;
  std::optional<double> t_resume;    ///< when released (empty while stopped)
  bool stop_model_exceeded = false;  ///< t_standstill - t_trigger > max_stop_time
  std::string detail;                ///< e.g. the fault's message
  /// t_resume - t_trigger, or up to `t` for a stop that has not ended.
  double Duration(double t) const { return t_resume.value_or(t) - t_trigger; }
};

/// The interface every safety controller implements.
class SafetyController {
 public:
  virtual ~SafetyController() = default;
  /// One control step. @throws std::invalid_argument on inconsistent input sizes or dt <= 0.
  virtual ControllerOutput Update(const ControllerInput& input) = 0;
  virtual ControllerState state() const = 0;
  virtual ControllerMode mode() const = 0;
  /// Every protective stop so far, in order (the last one may still be open).
  virtual const std::vector<StopEvent>& stop_events() const = 0;
  /// Every reroute attempt so far, in order.
  virtual const std::vector<RerouteAttempt>& reroute_attempts() const = 0;
};

/// Builds the controller of options.mode, wrapped so that an exception or a non-finite value
/// inside it becomes a protective stop (CONTROLLER_FAULT) and the run goes on.
/// @throws std::invalid_argument if options are invalid
std::unique_ptr<SafetyController> MakeSafetyController(const ControllerOptions& options);

/// The fail-safe wrapper MakeSafetyController applies (public for tests): forwards to `inner`;
/// when inner throws or returns a non-finite alpha, brakes at the stop model's rate, records a
/// CONTROLLER_FAULT stop and holds until inner has answered normally for resume_delay.
std::unique_ptr<SafetyController> MakeFailSafeController(std::unique_ptr<SafetyController> inner,
                                                         const SsmOptions& ssm);

}  // namespace foresight::sim
