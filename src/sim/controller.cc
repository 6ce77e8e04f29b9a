// Implementation of foresight/sim/controller.h.
#include "foresight/sim/controller.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "enum_names.h"
#include "foresight/predictor/error.h"
#include "foresight/sim/plan_check.h"
#include "foresight/sim/scene.h"
#include "numeric.h"

namespace foresight::sim {

namespace {

using internal::FromName;
using internal::ToName;

// Rounding slack on time comparisons [s].
constexpr double kTimeSlack = 1e-12;

constexpr std::array<const char*, 5> kControllerModeNames = {"none", "reactive",
                                                             "constant_velocity", "gp", "oracle"};
constexpr std::array<const char*, 5> kControllerStateNames = {"NOMINAL", "SCALED", "REROUTING",
                                                              "PROTECTIVE_STOP", "HOLD"};
constexpr std::array<const char*, kNumStopCauses> kStopCauseNames = {
    "CURRENT_VIOLATION", "PREDICTED_NO_ALTERNATIVE", "PREDICTION_STALE", "CONTACT",
    "CONTROLLER_FAULT"};

}  // namespace

const char* ControllerModeToString(ControllerMode mode) {
  return ToName(mode, kControllerModeNames);
}
bool StringToControllerMode(std::string_view name, ControllerMode* mode) {
  return FromName(name, kControllerModeNames, mode);
}
bool IsPredictiveMode(ControllerMode mode) {
  return mode == ControllerMode::kConstantVelocity || mode == ControllerMode::kGp ||
         mode == ControllerMode::kOracle;
}
const char* ControllerStateToString(ControllerState state) {
  return ToName(state, kControllerStateNames);
}
bool StringToControllerState(std::string_view name, ControllerState* state) {
  return FromName(name, kControllerStateNames, state);
}
const char* StopCauseToString(StopCause cause) { return ToName(cause, kStopCauseNames); }

bool PredictiveOptions::IsValid(std::string* error) const {
  auto fail = [&](const char* name, double value, const char* requirement) {
    if (error != nullptr) {
      std::ostringstream out;
      out << "PredictiveOptions::" << name << " = " << value << "; must be " << requirement;
      *error = out.str();
    }
    return false;
  };
  auto in = [](double x, double lo, double hi) { return std::isfinite(x) && x >= lo && x <= hi; };
  if (!(in(check_horizon, 0.0, 2.0) && check_horizon > 0.0)) {
    return fail("check_horizon", check_horizon, "in (0, 2]");
  }
  if (!in(stop_hold, 0.0, 2.0)) return fail("stop_hold", stop_hold, "in [0, 2]");
  if (!(in(max_prediction_age, 0.0, 1.0) && max_prediction_age > 0.0)) {
    return fail("max_prediction_age", max_prediction_age, "in (0, 1]");
  }
  if (!in(reroute_alpha, 0.0, 1.0)) return fail("reroute_alpha", reroute_alpha, "in [0, 1]");
  if (!in(reroute_delay, 0.0, 10.0)) return fail("reroute_delay", reroute_delay, "in [0, 10]");
  if (!in(reroute_min_alpha, 0.0, 1.0)) {
    return fail("reroute_min_alpha", reroute_min_alpha, "in [0, 1]");
  }
  if (!in(reroute_min_gain, 0.0, 1.0)) {
    return fail("reroute_min_gain", reroute_min_gain, "in [0, 1]");
  }
  if (!(in(reroute_clear_time, 0.0, 2.0) && reroute_clear_time > 0.0)) {
    return fail("reroute_clear_time", reroute_clear_time, "in (0, 2]");
  }
  if (!in(reroute_min_interval, 0.0, 100.0)) {
    return fail("reroute_min_interval", reroute_min_interval, "in [0, 100]");
  }
  if (!(reroute_max_candidates >= 1 && reroute_max_candidates <= 3)) {
    return fail("reroute_max_candidates", reroute_max_candidates, "in [1, 3]");
  }
  if (!in(reroute_lift, 0.0, 0.5)) return fail("reroute_lift", reroute_lift, "in [0, 0.5]");
  if (!in(reroute_shift, 0.0, 0.5)) return fail("reroute_shift", reroute_shift, "in [0, 0.5]");
  return true;
}

bool ControllerOptions::IsValid(std::string* error) const {
  const auto m = static_cast<size_t>(mode);
  if (m >= kControllerModeNames.size()) {
    if (error != nullptr) *error = "ControllerOptions::mode = " + std::to_string(m) + "; unknown";
    return false;
  }
  return ssm.IsValid(error) && body.IsValid(error) && predictive.IsValid(error);
}

namespace {

// Structural errors of the caller (sizes, dt): std::invalid_argument, never a fault.
void CheckInput(const ControllerInput& input) {
  FORESIGHT_THROW_UNLESS(input.dt > 0.0, "dt = " + std::to_string(input.dt) + "; must be > 0");
  const size_t n = input.robot.capsules.size();
  FORESIGHT_THROW_UNLESS(input.robot.capsule_names.empty() || input.robot.capsule_names.size() == n,
                         std::to_string(input.robot.capsule_names.size()) + " names for " +
                             std::to_string(n) + " capsules");
  FORESIGHT_THROW_UNLESS(input.robot.max_alpha_decrease_rate >= 0.0);
}

bool IsFinite(const Capsule& c) {
  return c.p0.allFinite() && c.p1.allFinite() && std::isfinite(c.radius);
}
bool IsFinite(const CapsuleVelocity& v) { return v.v0.allFinite() && v.v1.allFinite(); }
template <typename T>
bool AllFinite(const std::vector<T>& values) {
  return std::all_of(values.begin(), values.end(), [](const T& v) { return IsFinite(v); });
}

// Which region stopped the slowest plan, for the stop's detail: "right_hand region (radius
// 0.31 m) at +0.48 s on link6, 0.08 s ahead" (the region's time from the observation, the
// conflict's from now).
std::string DescribeConflict(const PlanCheckResult& r, const RegionTimeline& regions,
                             const std::vector<std::string>& capsule_names) {
  if (r.pass || r.hit.part < 0) return "";
  const double t_region = r.hit.step * regions.step_dt();
  const std::string robot = r.hit.robot >= 0 && r.hit.robot < static_cast<int>(capsule_names.size())
                                ? capsule_names[r.hit.robot]
                                : "capsule " + std::to_string(r.hit.robot);
  const double radius = regions.step(r.hit.step)[r.hit.part].radius;
  char text[200];
  std::snprintf(text, sizeof(text), "%s region (radius %.2f m) at +%.2f s on %s, %.2f s ahead",
                HumanPartToString(static_cast<HumanPart>(r.hit.part)), radius, t_region,
                robot.c_str(), r.t_c);
  return text;
}

// A NaN or infinity in what the controller measures is a fault (the fail-safe wrapper stops).
void CheckFinite(const ControllerInput& input) {
  if (!std::isfinite(input.t) || !AllFinite(input.robot.capsules) ||
      !AllFinite(input.robot.velocity) || !AllFinite(input.robot.nominal_velocity) ||
      !AllFinite(input.human.current) || std::isnan(input.robot.alpha)) {
    throw std::runtime_error(
        "non-finite value in the controller input at t = " + std::to_string(input.t) + " s");
  }
}

// The controllers command alpha for the coming control period and see its effect one step
// later, so they scale for the separation that may be left by then (AssessSsm's lookahead).
SsmAssessment Assess(const ControllerInput& input, const SsmOptions& options) {
  return AssessSsm(input.robot.capsules, input.robot.velocity, input.robot.nominal_velocity,
                   input.human.current, options, input.dt);
}

// The guard of safety.md 4.3: ISO's formulas with v_h = 0 on the observed geometry.
SsmOptions GuardOptions(const SsmOptions& ssm) {
  SsmOptions guard = ssm;
  guard.human_speed_rule = HumanSpeedRule::kFixed;
  guard.human_speed = 0.0;
  return guard;
}

// The stop / hold / resume machine of safety.md 6, shared by every controller that stops:
// a trigger opens a StopEvent and brakes alpha at the stop model's rate (category 2); at
// alpha = 0 it holds; the resume condition must then hold for resume_delay to release.
class StopMachine {
 public:
  explicit StopMachine(const SsmOptions& options) : options_(options) {}

  ControllerState state() const { return state_; }
  bool stopped() const { return IsStopped(state_); }
  double alpha() const { return alpha_; }
  const std::vector<StopEvent>& events() const { return events_; }

  void Trigger(double t, StopCause cause, const SsmAssessment& ssm, std::string detail,
               ControllerOutput* out) {
    if (stopped()) return;
    StopEvent event;
    event.t_trigger = t;
    event.cause = cause;
    event.separation = ssm.min_separation;
    event.protective_separation = ssm.protective_separation;
    event.robot_speed = ssm.max_robot_speed;
    event.detail = std::move(detail);
    events_.push_back(std::move(event));
    state_ = ControllerState::kProtectiveStop;
    clear_time_ = 0.0;
    out->stop_triggered = true;
  }

  // While stopped: brake, mark the standstill, count the resume condition, release.
  void StepStopped(double t, double dt, bool resume_ok, double decrease_rate, double robot_speed,
                   ControllerOutput* out) {
    if (!stopped()) return;
    StopEvent& event = events_.back();
    out->alpha_target = 0.0;
    if (state_ == ControllerState::kProtectiveStop) {
      event.braking_distance += robot_speed * dt;
      alpha_ = RateLimitSpeedScale(alpha_, 0.0, dt, options_.alpha_increase_rate, decrease_rate);
      if (alpha_ <= 0.0) {
        state_ = ControllerState::kHold;
        event.t_standstill = t;
        event.stop_model_exceeded = t - event.t_trigger > options_.max_stop_time;
      }
    }
    clear_time_ = resume_ok ? clear_time_ + dt : 0.0;
    if (state_ == ControllerState::kHold && clear_time_ >= options_.resume_delay - kTimeSlack) {
      event.t_resume = t;
      out->resumed = true;
      state_ = ControllerState::kScaled;
    }
  }

  // While running: alpha follows the target within the rate limits of 4.3.
  void StepRunning(double alpha_target, double dt, double decrease_rate, ControllerOutput* out) {
    if (stopped()) return;
    out->alpha_target = alpha_target;
    alpha_ =
        RateLimitSpeedScale(alpha_, alpha_target, dt, options_.alpha_increase_rate, decrease_rate);
    state_ = alpha_ >= 1.0 ? ControllerState::kNominal : ControllerState::kScaled;
  }

  void set_state(ControllerState state) { state_ = state; }
  // While another controller commands (the fail-safe wrapper between faults): the next stop
  // brakes from what it commanded.
  void Follow(double alpha) { alpha_ = alpha; }

 private:
  SsmOptions options_;
  ControllerState state_ = ControllerState::kNominal;
  double alpha_ = 1.0;       // last commanded alpha
  double clear_time_ = 0.0;  // how long the resume condition has held [s]
  std::vector<StopEvent> events_;
};

// The reactive law (ISO SSM on the current geometry): scale by alpha_now, stop on a violation,
// alpha_now = 0 or contact, resume when d >= S_p(v_resume) + margin has held. `cause` names a
// violation stop (CURRENT_VIOLATION, or PREDICTION_STALE when a predictive mode falls back).
void ApplyReactiveLaw(const ControllerInput& input, StopCause cause, const SsmOptions& o,
                      StopMachine* machine, ControllerOutput* out) {
  const double decrease_rate = input.robot.max_alpha_decrease_rate;
  const bool contact = input.robot.human_contact;
  if (contact) {
    machine->Trigger(input.t, StopCause::kContact, out->ssm, "", out);
  } else if (out->ssm.violation || out->alpha_now <= 0.0) {
    machine->Trigger(input.t, cause, out->ssm, out->fallback_reason, out);
  }
  const bool resume_ok = !contact && out->ssm.resume_clearance >= o.resume_margin;
  machine->StepStopped(input.t, input.dt, resume_ok, decrease_rate, out->ssm.max_robot_speed, out);
  machine->StepRunning(out->alpha_now, input.dt, decrease_rate, out);
}

// Mode `none`: the robot runs its plan at full speed; the ISO check still feeds the metrics.
class NoneController final : public SafetyController {
 public:
  explicit NoneController(const ControllerOptions& options) : options_(options) {}

  ControllerOutput Update(const ControllerInput& input) override {
    CheckInput(input);
    CheckFinite(input);
    ControllerOutput out;
    out.ssm = Assess(input, options_.ssm);
    out.alpha_now = out.ssm.alpha_now;
    return out;
  }
  ControllerState state() const override { return ControllerState::kNominal; }
  ControllerMode mode() const override { return ControllerMode::kNone; }
  const std::vector<StopEvent>& stop_events() const override { return events_; }
  const std::vector<RerouteAttempt>& reroute_attempts() const override { return reroutes_; }

 private:
  ControllerOptions options_;
  std::vector<StopEvent> events_;         // always empty
  std::vector<RerouteAttempt> reroutes_;  // always empty
};

// Mode `reactive`: alpha = alpha_now (4.1), rate-limited (4.3); a protective stop (6) when the
// current pairwise check fails, alpha_now reaches 0 or the human is touched; released after
// the resume condition has held for resume_delay at standstill.
class ReactiveController final : public SafetyController {
 public:
  explicit ReactiveController(const ControllerOptions& options)
      : options_(options), machine_(options.ssm) {}

  ControllerOutput Update(const ControllerInput& input) override {
    CheckInput(input);
    CheckFinite(input);
    ControllerOutput out;
    out.ssm = Assess(input, options_.ssm);
    out.alpha_now = out.ssm.alpha_now;
    ApplyReactiveLaw(input, StopCause::kCurrentViolation, options_.ssm, &machine_, &out);
    out.alpha = machine_.alpha();
    out.state = machine_.state();
    return out;
  }
  ControllerState state() const override { return machine_.state(); }
  ControllerMode mode() const override { return ControllerMode::kReactive; }
  const std::vector<StopEvent>& stop_events() const override { return machine_.events(); }
  const std::vector<RerouteAttempt>& reroute_attempts() const override { return reroutes_; }

 private:
  ControllerOptions options_;
  StopMachine machine_;
  std::vector<RerouteAttempt> reroutes_;  // always empty
};

// Remaining path time of the plan until it reaches the goal of its current move [s].
double PathTimeToGoal(const Trajectory& trajectory) {
  for (const Trajectory::Segment& segment : trajectory.segments()) {
    if (segment.goal >= 0) {
      return std::max(0.0, segment.s_begin + segment.duration - trajectory.path_time());
    }
  }
  return 0.0;
}

// True if every capsule of the arm above the base (links >= 2) stays above the table top.
bool ClearsTable(const RobotCapsuleModel& model, const PandaVector& q) {
  std::vector<Capsule> capsules;
  model.CalcCapsules(q, &capsules);
  const auto& table = PandaCapsules();
  for (size_t i = 0; i < capsules.size(); ++i) {
    if (table[i].link < 2) continue;
    const double z = std::min(capsules[i].p0.z(), capsules[i].p1.z()) - capsules[i].radius;
    if (z < kTableHeight) return false;
  }
  return true;
}

// The predictive modes (constant_velocity, gp, oracle): one code path, alpha =
// min(alpha_guard, alpha_pred) (safety.md 4.3), reroute (5), stops and resume (6).
class PredictiveController final : public SafetyController {
 public:
  explicit PredictiveController(const ControllerOptions& options)
      : options_(options),
        guard_options_(GuardOptions(options.ssm)),
        check_options_(PlanCheckOptions::From(options.ssm, options.predictive)),
        machine_(options.ssm) {}

  ControllerOutput Update(const ControllerInput& input) override {
    CheckInput(input);
    CheckFinite(input);
    FORESIGHT_THROW_UNLESS(input.robot.plan != nullptr,
                           std::string("controller mode ") + ControllerModeToString(options_.mode) +
                               " needs the robot's plan (RobotSafetyInput::plan)");
    const SsmOptions& o = options_.ssm;
    const PredictiveOptions& p = options_.predictive;
    ControllerOutput out;
    out.ssm = Assess(input, o);
    out.alpha_now = out.ssm.alpha_now;

    // Is the forecast usable? (3.3: a missing forecast is never "no human".)
    const HumanOccupancy& human = input.human;
    bool failed = human.forecast_failed;
    std::string failure = human.forecast_error;
    if (!failed) {
      for (const auto& step : human.predicted) {
        if (!AllFinite(step)) {
          failed = true;
          failure = "non-finite predicted region";
          break;
        }
      }
    }
    if (failed) {
      out.fallback = true;
      out.fallback_reason = "failed: " + failure;
      low_pred_time_ = 0.0;
      machine_.Trigger(input.t, StopCause::kPredictionStale, out.ssm, out.fallback_reason, &out);
      // Stay stopped while the forecast fails; the reactive resume needs a usable forecast.
      machine_.StepStopped(input.t, input.dt, false, input.robot.max_alpha_decrease_rate,
                           out.ssm.max_robot_speed, &out);
      return Finish(out);
    }
    // Age in whole frames (3.3's "older than 2 frames"): the time since the current frame began
    // does not count, or a latency of 2 frames would make most steps stale.
    const double age = input.t - human.t_observed;
    const double frames_old = std::floor((age + kTimeSlack) / human.step_dt);
    if (human.predicted.empty() || frames_old * human.step_dt > p.max_prediction_age + kTimeSlack) {
      out.fallback = true;
      out.fallback_reason = human.predicted.empty() ? "missing" : "stale";
      low_pred_time_ = 0.0;
      ApplyReactiveLaw(input, StopCause::kPredictionStale, o, &machine_, &out);
      return Finish(out);
    }

    // The guard (v_h = 0, observed geometry) and the forecast check.
    const SsmAssessment guard =
        AssessSsm(input.robot.capsules, input.robot.velocity, input.robot.nominal_velocity,
                  human.current, guard_options_, input.dt);
    out.alpha_guard = guard.alpha_now;
    const RegionTimeline regions(human, check_options_);
    const PlanPreview& plan = *input.robot.plan;
    const PredictionSpeedScale scale =
        CalcPredictionSpeedScale(plan, input.t, regions, check_options_);
    out.alpha_pred = scale.alpha_pred;
    out.t_c = scale.full.t_c;
    if (!scale.full.pass) {
      out.regions_used = regions.WindowRegions(scale.full.t_window_begin, scale.full.t_window_end);
    }

    const bool iso = p.iso_floor;
    const double alpha_current = iso ? out.alpha_now : out.alpha_guard;

    // Reroute (5): after the command min(alpha_guard, alpha_pred) has stayed below
    // reroute_alpha for reroute_delay. (Safety.md names alpha_pred; with a short check horizon
    // the plan check sees a blocked path only shortly before it, while the guard already holds
    // the robot back: what matters is that the robot is held, whichever term holds it.)
    // Or (5's second trigger) as soon as the plan is slowed by a conflict expected to outlast
    // reroute_clear_time: a detour is then tried while the robot is still clear of the region,
    // not only once it is held at its edge, where every candidate from there conflicts at once.
    const double alpha_held = std::min(alpha_current, out.alpha_pred);
    low_pred_time_ = alpha_held < p.reroute_alpha ? low_pred_time_ + input.dt : 0.0;
    // One conflict: until the plan passes at full speed and the robot is not held.
    if (scale.full.pass && low_pred_time_ == 0.0) conflict_candidates_ = 0;
    if (p.reroute && conflict_candidates_ < p.reroute_max_candidates &&
        input.t - last_reroute_ >= p.reroute_min_interval - kTimeSlack) {
      const bool held = low_pred_time_ >= p.reroute_delay - kTimeSlack;
      const bool lasting =
          !held && !scale.full.pass &&
          !(CalcConflictClearTime(plan, p.reroute_min_alpha, input.t, regions, check_options_,
                                  p.reroute_clear_time) <= p.reroute_clear_time);
      if (held || lasting) {
        TryReroute(input, plan, regions, scale, guard, alpha_held, &out);
      }
    }

    const bool violation = iso ? out.ssm.violation : guard.violation;
    const double clearance = iso ? out.ssm.resume_clearance : guard.resume_clearance;
    const bool contact = input.robot.human_contact;
    if (contact) {
      machine_.Trigger(input.t, StopCause::kContact, out.ssm, "", &out);
    } else if (violation || alpha_current <= 0.0) {
      machine_.Trigger(input.t, StopCause::kCurrentViolation, out.ssm, "", &out);
    } else if (out.alpha_pred <= 0.0 && !out.reroute) {
      machine_.Trigger(input.t, StopCause::kPredictedNoAlternative, out.ssm,
                       DescribeConflict(scale.slowest, regions, input.robot.capsule_names), &out);
    }
    const bool resume_ok =
        !contact && clearance >= o.resume_margin && out.alpha_pred >= o.resume_alpha - kTimeSlack;
    machine_.StepStopped(input.t, input.dt, resume_ok, input.robot.max_alpha_decrease_rate,
                         out.ssm.max_robot_speed, &out);
    machine_.StepRunning(std::min(alpha_current, out.alpha_pred), input.dt,
                         input.robot.max_alpha_decrease_rate, &out);
    // REROUTING while the robot follows an accepted detour to its goal.
    if (detour_goal_ >= 0 && plan.trajectory().current_goal() != detour_goal_ && !out.reroute) {
      detour_goal_ = -1;
    }
    if (detour_goal_ >= 0 && !machine_.stopped()) machine_.set_state(ControllerState::kRerouting);
    return Finish(out);
  }

  ControllerState state() const override { return machine_.state(); }
  ControllerMode mode() const override { return options_.mode; }
  const std::vector<StopEvent>& stop_events() const override { return machine_.events(); }
  const std::vector<RerouteAttempt>& reroute_attempts() const override { return reroutes_; }

 private:
  ControllerOutput& Finish(ControllerOutput& out) const {
    out.alpha = machine_.alpha();
    out.state = machine_.state();
    return out;
  }

  // Candidates of safety.md 5: the midpoint of the current move's TCP path lifted, shifted
  // sideways away from the conflicting region, or both; each solved by IK, checked against the
  // limits, the table and 3.4 at alpha >= reroute_min_alpha, and accepted only if it reaches
  // the goal at least reroute_min_gain sooner than waiting and then continuing.
  void TryReroute(const ControllerInput& input, const PlanPreview& plan,
                  const RegionTimeline& regions, const PredictionSpeedScale& scale,
                  const SsmAssessment& guard, double alpha_held, ControllerOutput* out) {
    const PredictiveOptions& p = options_.predictive;
    const Trajectory& trajectory = plan.trajectory();
    const int goal = trajectory.current_goal();
    if (goal < 0) return;
    const RobotCapsuleModel& model = plan.model();
    const PandaVector q_now = trajectory.position();
    const PandaVector q_goal = trajectory.waypoints()[goal];
    const Eigen::Vector3d p_now = model.CalcTcpPosition(q_now);
    const Eigen::Vector3d p_goal = model.CalcTcpPosition(q_goal);
    const Eigen::Vector3d mid = 0.5 * (p_now + p_goal);
    // The conflicting region's closest axis point to the midpoint ("the person").
    // The person: the conflicting region of the plan check, else the guard's closest part.
    const PlanCheckResult& conflict = scale.full.pass ? scale.slowest : scale.full;
    Eigen::Vector3d person = guard.human_index >= 0 ? guard.p_W_human : mid;
    if (!conflict.pass && conflict.hit.step >= 0 && conflict.hit.part >= 0) {
      const Capsule& c = regions.step(conflict.hit.step)[conflict.hit.part];
      person = CalcSegmentClosestPoints(c.p0, c.p1, mid, mid).p_a;
    }
    Eigen::Vector3d side = Eigen::Vector3d::UnitZ().cross(p_goal - p_now);
    side.z() = 0.0;
    if (side.norm() < 1e-6) side = Eigen::Vector3d(mid.x() - person.x(), mid.y() - person.y(), 0);
    if (side.norm() < 1e-6) side = Eigen::Vector3d::UnitY();
    side.normalize();
    if (side.dot(mid - person) < 0.0) side = -side;  // away from the person
    const Eigen::Vector3d lift = p.reroute_lift * Eigen::Vector3d::UnitZ();
    const std::array<std::pair<const char*, Eigen::Vector3d>, 3> candidates = {
        {{"lift", mid + lift},
         {"shift", mid + p.reroute_shift * side},
         {"lift_shift", mid + lift + p.reroute_shift * side}}};

    const double path_to_goal = PathTimeToGoal(trajectory);
    const double t_wait = alpha_held > 0.0
                              ? path_to_goal / alpha_held
                              // Waiting: the conflict is taken to last the checked horizon.
                              : p.check_horizon + path_to_goal;
    for (const auto& [kind, via] : candidates) {
      if (conflict_candidates_ >= p.reroute_max_candidates) break;
      ++conflict_candidates_;
      RerouteAttempt attempt;
      attempt.t = input.t;
      attempt.kind = kind;
      attempt.via_W = via;
      attempt.t_finish_wait = t_wait;
      attempt.outcome =
          EvaluateCandidate(input, plan, regions, via, mid, person, q_now, q_goal, &attempt);
      attempt.accepted = attempt.outcome == "accepted";
      reroutes_.push_back(attempt);
      out->reroute_attempts.push_back(attempt);
      if (attempt.accepted) {
        out->reroute = std::vector<Eigen::VectorXd>{accepted_via_};
        last_reroute_ = input.t;
        detour_goal_ = goal;
        conflict_candidates_ = 0;
        low_pred_time_ = 0.0;
        return;
      }
    }
  }

  std::string EvaluateCandidate(const ControllerInput& input, const PlanPreview& plan,
                                const RegionTimeline& regions, const Eigen::Vector3d& via,
                                const Eigen::Vector3d& mid, const Eigen::Vector3d& person,
                                const PandaVector& q_now, const PandaVector& q_goal,
                                RerouteAttempt* attempt) {
    const PredictiveOptions& p = options_.predictive;
    const RobotCapsuleModel& model = plan.model();
    // Never toward the person (5): the via point must not be nearer the region than the path.
    if ((via - person).norm() < (mid - person).norm() - 1e-9) return "toward_person";
    const std::optional<PandaVector> q_via = SolveTcpIkOwnFk(model, via, 0.5 * (q_now + q_goal));
    if (!q_via) return "ik_failed";
    if (!IsWithinJointLimits(*q_via)) return "joint_limits";
    // The straight joint-space moves now -> via -> goal must clear the table.
    for (int i = 0; i <= 8; ++i) {
      const double u = i / 8.0;
      if (!ClearsTable(model, q_now + u * (*q_via - q_now)) ||
          !ClearsTable(model, *q_via + u * (q_goal - *q_via))) {
        return "static_obstacle";
      }
    }
    Trajectory detour = plan.trajectory();
    detour.ReplaceCurrentSegment({Eigen::VectorXd(*q_via)});
    const PlanPreview detour_plan(detour, model);
    for (double alpha : kPredictionSpeedCandidates) {
      if (alpha < p.reroute_min_alpha - kTimeSlack) break;
      if (CheckRetimedPlan(detour_plan, alpha, input.t, regions, check_options_).pass) {
        attempt->alpha = alpha;
        break;
      }
    }
    if (attempt->alpha <= 0.0) return "conflict";
    attempt->t_finish = PathTimeToGoal(detour) / attempt->alpha;
    if (attempt->t_finish > (1.0 - p.reroute_min_gain) * attempt->t_finish_wait) return "no_gain";
    accepted_via_ = *q_via;
    return "accepted";
  }

  ControllerOptions options_;
  SsmOptions guard_options_;
  PlanCheckOptions check_options_;
  StopMachine machine_;
  std::vector<RerouteAttempt> reroutes_;
  double low_pred_time_ = 0.0;        // how long alpha_pred < reroute_alpha [s]
  int conflict_candidates_ = 0;       // candidates tried in the current conflict
  double last_reroute_ = -kInfinity;  // time of the last accepted reroute [s]
  int detour_goal_ = -1;              // goal of the detour being followed, or -1
  Eigen::VectorXd accepted_via_;
};

// See MakeFailSafeController.
class FailSafeController final : public SafetyController {
 public:
  FailSafeController(std::unique_ptr<SafetyController> inner, const SsmOptions& ssm)
      : inner_(std::move(inner)), ssm_(ssm), machine_(ssm) {}

  ControllerOutput Update(const ControllerInput& input) override {
    CheckInput(input);  // the caller's structural errors are not faults
    ControllerOutput out;
    std::string fault;
    try {
      out = inner_->Update(input);
      if (!std::isfinite(out.alpha) || !std::isfinite(out.alpha_target)) {
        fault = "non-finite alpha from the " + std::string(ControllerModeToString(mode())) +
                " controller";
      }
    } catch (const std::exception& e) {
      fault = e.what();
    }
    if (!fault.empty()) {
      out = ControllerOutput{};
      // The metrics still need the ISO check; with non-finite input it is not finite either.
      try {
        out.ssm = Assess(input, ssm_);
      } catch (const std::exception&) {
        out.ssm = SsmAssessment{};
      }
      out.alpha_now = out.ssm.alpha_now;
      out.fallback = true;
      out.fallback_reason = "fault: " + fault;
      machine_.Trigger(input.t, StopCause::kControllerFault, out.ssm, fault, &out);
    }
    if (machine_.stopped()) {
      // Held until the inner controller has answered normally for resume_delay; on release
      // its answer of this step goes out.
      const double inner_target = out.alpha_target;
      machine_.StepStopped(input.t, input.dt, fault.empty(), input.robot.max_alpha_decrease_rate,
                           out.ssm.max_robot_speed, &out);
      if (machine_.stopped()) {
        out.alpha = machine_.alpha();
        out.state = machine_.state();
      } else {
        out.alpha_target = inner_target;
      }
    }
    if (!machine_.stopped()) machine_.Follow(out.alpha);
    MergeEvents();
    return out;
  }
  ControllerState state() const override {
    return machine_.stopped() ? machine_.state() : inner_->state();
  }
  ControllerMode mode() const override { return inner_->mode(); }
  const std::vector<StopEvent>& stop_events() const override { return events_; }
  const std::vector<RerouteAttempt>& reroute_attempts() const override {
    return inner_->reroute_attempts();
  }

 private:
  void MergeEvents() {
    const auto& inner = inner_->stop_events();
    const auto& faults = machine_.events();
    events_.assign(inner.begin(), inner.end());
    events_.insert(events_.end(), faults.begin(), faults.end());
    std::stable_sort(events_.begin(), events_.end(), [](const StopEvent& a, const StopEvent& b) {
      return a.t_trigger < b.t_trigger;
    });
  }

  std::unique_ptr<SafetyController> inner_;
  SsmOptions ssm_;
  StopMachine machine_;  // the CONTROLLER_FAULT stops; follows the inner command otherwise
  std::vector<StopEvent> events_;
};

}  // namespace

std::unique_ptr<SafetyController> MakeFailSafeController(std::unique_ptr<SafetyController> inner,
                                                         const SsmOptions& ssm) {
  FORESIGHT_THROW_UNLESS(inner != nullptr);
  return std::make_unique<FailSafeController>(std::move(inner), ssm);
}

std::unique_ptr<SafetyController> MakeSafetyController(const ControllerOptions& options) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  std::unique_ptr<SafetyController> inner;
  switch (options.mode) {
    case ControllerMode::kNone:
      inner = std::make_unique<NoneController>(options);
      break;
    case ControllerMode::kReactive:
      inner = std::make_unique<ReactiveController>(options);
      break;
    case ControllerMode::kConstantVelocity:
    case ControllerMode::kGp:
    case ControllerMode::kOracle:
      inner = std::make_unique<PredictiveController>(options);
      break;
  }
  FORESIGHT_DEMAND(inner != nullptr);
  return MakeFailSafeController(std::move(inner), options.ssm);
}

}  // namespace foresight::sim
