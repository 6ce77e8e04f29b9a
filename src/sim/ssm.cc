// Implementation of foresight/sim/ssm.h.
#include "foresight/sim/ssm.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include "foresight/predictor/error.h"

namespace foresight::sim {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// Slack for S_p(alpha v) <= d after rounding [m].
constexpr double kSeparationSlack = 1e-12;
constexpr int kBisectionIterations = 60;

template <typename Enum, size_t N>
bool FromName(std::string_view name, const std::array<const char*, N>& names, Enum* value) {
  for (size_t i = 0; i < N; ++i) {
    if (name == names[i]) {
      *value = static_cast<Enum>(i);
      return true;
    }
  }
  return false;
}

template <typename Enum, size_t N>
const char* ToName(Enum value, const std::array<const char*, N>& names) {
  const auto i = static_cast<size_t>(value);
  FORESIGHT_THROW_UNLESS(i < N, "enum value " + std::to_string(i) + " out of range");
  return names[i];
}

constexpr std::array<const char*, 2> kHumanSpeedRuleNames = {"fixed", "iso13855"};
constexpr std::array<const char*, 2> kScalingLawNames = {"linear", "exact"};
constexpr std::array<const char*, 2> kControllerModeNames = {"none", "reactive"};
constexpr std::array<const char*, 5> kControllerStateNames = {"NOMINAL", "SCALED", "REROUTING",
                                                              "PROTECTIVE_STOP", "HOLD"};
constexpr std::array<const char*, 4> kStopCauseNames = {
    "CURRENT_VIOLATION", "PREDICTED_NO_ALTERNATIVE", "PREDICTION_STALE", "CONTACT"};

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
const char* ControllerModeToString(ControllerMode mode) {
  return ToName(mode, kControllerModeNames);
}
bool StringToControllerMode(std::string_view name, ControllerMode* mode) {
  return FromName(name, kControllerModeNames, mode);
}
const char* ControllerStateToString(ControllerState state) {
  return ToName(state, kControllerStateNames);
}
bool StringToControllerState(std::string_view name, ControllerState* state) {
  return FromName(name, kControllerStateNames, state);
}
const char* StopCauseToString(StopCause cause) { return ToName(cause, kStopCauseNames); }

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

bool ControllerOptions::IsValid(std::string* error) const {
  const auto m = static_cast<size_t>(mode);
  if (m >= kControllerModeNames.size()) {
    if (error != nullptr) *error = "ControllerOptions::mode = " + std::to_string(m) + "; unknown";
    return false;
  }
  return ssm.IsValid(error) && body.IsValid(error);
}

namespace {

void CheckInput(const ControllerInput& input) {
  FORESIGHT_THROW_UNLESS(input.dt > 0.0, "dt = " + std::to_string(input.dt) + "; must be > 0");
  const size_t n = input.robot.capsules.size();
  FORESIGHT_THROW_UNLESS(input.robot.capsule_names.empty() || input.robot.capsule_names.size() == n,
                         std::to_string(input.robot.capsule_names.size()) + " names for " +
                             std::to_string(n) + " capsules");
  FORESIGHT_THROW_UNLESS(input.robot.max_alpha_decrease_rate >= 0.0);
}

// The controllers command alpha for the coming control period and see its effect one step
// later, so they scale for the separation that may be left by then (AssessSsm's lookahead).
SsmAssessment Assess(const ControllerInput& input, const SsmOptions& options) {
  return AssessSsm(input.robot.capsules, input.robot.velocity, input.robot.nominal_velocity,
                   input.human.current, options, input.dt);
}

// Mode `none`: the robot runs its plan at full speed; the ISO check still feeds the metrics.
class NoneController final : public SafetyController {
 public:
  explicit NoneController(const ControllerOptions& options) : options_(options) {}

  ControllerOutput Update(const ControllerInput& input) override {
    CheckInput(input);
    ControllerOutput out;
    out.ssm = Assess(input, options_.ssm);
    out.alpha_now = out.ssm.alpha_now;
    return out;
  }
  ControllerState state() const override { return ControllerState::kNominal; }
  ControllerMode mode() const override { return ControllerMode::kNone; }
  const std::vector<StopEvent>& stop_events() const override { return events_; }

 private:
  ControllerOptions options_;
  std::vector<StopEvent> events_;  // always empty
};

// Mode `reactive`: alpha = alpha_now (4.1), rate-limited (4.3); a protective stop (6) when the
// current pairwise check fails, alpha_now reaches 0 or the human is touched; released after
// the resume condition has held for resume_delay at standstill.
class ReactiveController final : public SafetyController {
 public:
  explicit ReactiveController(const ControllerOptions& options) : options_(options) {}

  ControllerOutput Update(const ControllerInput& input) override {
    CheckInput(input);
    const SsmOptions& o = options_.ssm;
    ControllerOutput out;
    out.ssm = Assess(input, o);
    out.alpha_now = out.ssm.alpha_now;
    out.alpha_pred = 1.0;
    const double t = input.t;
    const double dt = input.dt;
    const double decrease_rate = input.robot.max_alpha_decrease_rate;

    if (!IsStopped(state_)) {
      const bool contact = input.robot.human_contact;
      const bool violation = out.ssm.violation || out.alpha_now <= 0.0;
      if (contact || violation) {
        StopEvent event;
        event.t_trigger = t;
        event.cause = contact ? StopCause::kContact : StopCause::kCurrentViolation;
        event.separation = out.ssm.min_separation;
        event.protective_separation = out.ssm.protective_separation;
        event.robot_speed = out.ssm.max_robot_speed;
        events_.push_back(event);
        state_ = ControllerState::kProtectiveStop;
        clear_time_ = 0.0;
        out.stop_triggered = true;
      }
    }

    if (IsStopped(state_)) {
      StopEvent& event = events_.back();
      out.alpha_target = 0.0;
      if (state_ == ControllerState::kProtectiveStop) {
        event.braking_distance += out.ssm.max_robot_speed * dt;
        alpha_ = RateLimitSpeedScale(alpha_, 0.0, dt, o.alpha_increase_rate, decrease_rate);
        if (alpha_ <= 0.0) {
          state_ = ControllerState::kHold;
          event.t_standstill = t;
          event.stop_model_exceeded = t - event.t_trigger > o.max_stop_time;
        }
      }
      const bool clear = !input.robot.human_contact && out.ssm.resume_clearance >= o.resume_margin;
      clear_time_ = clear ? clear_time_ + dt : 0.0;
      if (state_ == ControllerState::kHold && clear_time_ >= o.resume_delay - 1e-12) {
        event.t_resume = t;
        out.resumed = true;
        state_ = ControllerState::kScaled;
      }
    }

    if (!IsStopped(state_)) {
      out.alpha_target = out.alpha_now;
      alpha_ =
          RateLimitSpeedScale(alpha_, out.alpha_target, dt, o.alpha_increase_rate, decrease_rate);
      state_ = alpha_ >= 1.0 ? ControllerState::kNominal : ControllerState::kScaled;
    }
    out.alpha = alpha_;
    out.state = state_;
    return out;
  }
  ControllerState state() const override { return state_; }
  ControllerMode mode() const override { return ControllerMode::kReactive; }
  const std::vector<StopEvent>& stop_events() const override { return events_; }

 private:
  ControllerOptions options_;
  ControllerState state_ = ControllerState::kNominal;
  double alpha_ = 1.0;       // last commanded alpha
  double clear_time_ = 0.0;  // how long the resume condition has held [s]
  std::vector<StopEvent> events_;
};

}  // namespace

std::unique_ptr<SafetyController> MakeSafetyController(const ControllerOptions& options) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  switch (options.mode) {
    case ControllerMode::kNone:
      return std::make_unique<NoneController>(options);
    case ControllerMode::kReactive:
      return std::make_unique<ReactiveController>(options);
  }
  FORESIGHT_DEMAND(false);
  return nullptr;
}

}  // namespace foresight::sim
