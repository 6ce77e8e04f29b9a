// The check of a re-timed robot plan against the person's predicted regions (safety.md 3.4)
// and the prediction speed factor alpha_pred (4.2) built on it.
//
// For samples t_k = t_now + k dt, k = 0..n-1 (n covers the check horizon), with the robot at
// q(s_k) of the plan re-timed at a candidate alpha (robot_plan.h Retime), each robot capsule i
// at its planned velocity alpha_k dp/ds(s_k):
//
//   W_k   = [t_k, t_k + T_r + T_s,k + T_hold]
//   check:  for every robot capsule i at q(s_k) and every region r at a step in W_k,
//           distance(i, r) >= v_i (T_r + T_s,k / 2) + Z_r
//
// with v_i the planned link speed (the faster end point of capsule i; not the directed speed,
// which is no bound for a turning link: another of its points can close in faster). The stop is the
// one the trajectory executes (safety.md 6; ISO's S_s "measured along the planned path", 2.1):
// alpha falls linearly at the stop model's rate, so T_s,k = alpha_k / rate (the smaller rate of the
// braking's start and end) and a point covers v T_r + v T_s,k / 2 until it is still.
// This is the executed braking, not ISO's Cartesian a_s fallback of 2.5 m/s^2, which for the
// Panda at full speed overestimates the stop 2x (T_s 0.6 s against 0.3 s). T_hold
// (PredictiveOptions::stop_hold, 0 by default as in safety.md 3.4) would keep the window open
// while the stopped robot is held, so that it never stops where a region arrives a moment
// later; it is off because a stopped robot is what SSM lets the person approach, and the extra
// look-ahead into the forecast held the robot beside a standing person for good.
//
// Taking the union of the regions over W_k replaces ISO's S_h: where the person can be during
// the stop is already inside the predicted regions. The first failing k gives the predicted
// conflict time t_c = k dt. Steps of the timeline: j = 0 is the observed pose at t_observed
// (body radii + Z_d + half the motion to step 1), j >= 1 the predicted regions at
// t_observed + j dt. A window is the regions of the steps inside it and, at an end that falls
// between two steps, the linear interpolation of their regions (centres and radii) at that time:
// each step's region already carries half the motion to the next, so the union covers the time
// between steps, and the window does not jump by a whole step's growth as the forecast ages
// within its 40 ms (it used to take the whole next step, which made alpha_pred flicker between
// forecast updates). A window reaching past the last step F uses step F's regions grown by
// v_h (t - t_F) (the reachable-set fallback of 3.3).
//
//   const RegionTimeline regions(input.human, PlanCheckOptions::From(ssm, predictive));
//   const PredictionSpeedScale p = CalcPredictionSpeedScale(plan, t, regions, options);
//   p.alpha_pred;  // in [0.15, 1] (the candidates of 4.2, refined), or 0
#pragma once

#include <array>
#include <limits>
#include <span>
#include <vector>

#include "foresight/sim/controller.h"
#include "foresight/sim/robot_plan.h"
#include "foresight/sim/separation.h"

namespace foresight::sim {

/// The candidate path-speed factors of safety.md 4.2, largest first.
inline constexpr std::array<double, 5> kPredictionSpeedCandidates = {1.0, 0.75, 0.5, 0.3, 0.15};

/// Constants of the check.
struct PlanCheckOptions {
  double reaction_time = 0.15;      ///< [T_r] [s]
  double robot_uncertainty = 0.02;  ///< [Z_r] [m]
  double human_uncertainty = 0.02;  ///< [Z_d] added to the observed pose's radii [m]
  double human_speed = 2.0;         ///< [v_h] growth past the last predicted step [m/s]
  double check_horizon = 1.0;       ///< samples t_k within [t_now, t_now + this] [s]
  /// The stop window's extension past standstill (PredictiveOptions::stop_hold) [s].
  double hold_time = 0.0;
  /// Bisection steps between the largest passing and the smallest failing candidate (0: the
  /// candidates of 4.2 only).
  int refine_steps = 3;
  /// Our addition to 3.4 (PredictiveOptions::leave_regions): a failing sample still passes if,
  /// for every robot capsule and region of the window (a part at a step) that fail it together,
  /// the capsule's sweep over the stop starting at the sample is no nearer to that region than
  /// its sweep over the stop starting now. The stop is path-accurate (category 2), so the sweep is
  /// the path's stretch alpha (T_r + T_s / 2) long. Such a plan keeps the robot no nearer to where
  /// the person may be than stopping would: it lets a robot that a region has reached move out of
  /// it, never deeper into it, as ISO's directed speed lets a robot move away from the person.
  bool leave_regions = false;
  /// From the controller's options (human_speed: the rule's largest speed, MaxHumanSpeed).
  static PlanCheckOptions From(const SsmOptions& ssm, const PredictiveOptions& predictive);
};

/// Which region decided a window's distance.
struct WindowHit {
  int step = -1;   ///< timeline step j
  int part = -1;   ///< HumanPart index
  int robot = -1;  ///< robot capsule index
};

/// The person's regions over time, indexed by step j = 0..F.
class RegionTimeline {
 public:
  /// @throws std::invalid_argument if human.current is not kNumHumanParts capsules, a step of
  ///   human.predicted has another size, or step_dt <= 0
  RegionTimeline(const HumanOccupancy& human, const PlanCheckOptions& options);

  double t_observed() const { return t_observed_; }
  double step_dt() const { return dt_; }
  int last_step() const { return static_cast<int>(steps_.size()) - 1; }  ///< F
  /// The regions of step j (0..F), kNumHumanParts capsules.
  const std::vector<Capsule>& step(int j) const { return steps_[j]; }

  /// min signed distance [m] from the robot capsules to the union of the window's regions
  /// over [t_a, t_b] (its steps and interpolated ends), as defined above; each
  /// part is first tested against one bounding capsule of its window and examined step by
  /// step only if that bound is closer than `enough`: the result is exact below `enough` and
  /// only known to be >= `enough` above it.
  double CalcWindowDistance(std::span<const Capsule> robot, double t_a, double t_b, double enough,
                            WindowHit* hit = nullptr) const;
  /// How far the robot can come toward the regions during a stop: each capsule's link speed
  /// (its faster end point) times `time`, plus `margin`.
  struct StopReach {
    std::span<const CapsuleVelocity> velocity;  ///< (robot.size()) end-point velocities [m/s]
    double time = 0.0;                          ///< [s], T_r + T_s / 2 for a linear braking
    double margin = 0.0;                        ///< [Z_r] [m]
  };
  /// min over robot capsules i and window regions of (distance - v_i time - margin) [m]:
  /// exact where negative, a lower bound >= 0 otherwise.
  double CalcWindowMargin(std::span<const Capsule> robot, const StopReach& reach, double t_a,
                          double t_b, WindowHit* hit = nullptr) const;
  /// Per part, one capsule containing all of its regions over [t_a, t_b] (kNumHumanParts).
  void CalcWindowBounds(double t_a, double t_b, std::vector<Capsule>* bounds) const;
  /// The union regions of the window as drawn: every part's region at every step in it.
  std::vector<Capsule> WindowRegions(double t_a, double t_b) const;

 private:
  // The steps j_a..j_b bracketing [t_a, t_b]; f_a > 0 (f_b > 0) when t_a (t_b) falls between
  // steps, at that fraction of the interval from step j_a (j_b - 1); step F's growth v_h (t_b -
  // t_F) when the window reaches past it.
  struct Span {
    int j_a = 0, j_b = 0;
    double f_a = 0.0, f_b = 0.0;
    double growth = 0.0;
  };
  Span StepRange(double t_a, double t_b) const;
  // Part p's region at window step j: interpolated at an end between steps, grown past F.
  Capsule WindowRegion(const Span& w, int j, int p) const;
  // min over capsules of distance - required, exact below `enough`, a lower bound above.
  double CalcMargin(std::span<const Capsule> robot, const StopReach& reach, double t_a, double t_b,
                    double enough, WindowHit* hit) const;
  // The window's steps and, per part, one capsule containing all its regions in the window.
  void WindowBounds(const Span& w, std::vector<Capsule>* bounds) const;

  double t_observed_ = 0.0;
  double dt_ = 0.04;
  double human_speed_ = 2.0;
  std::vector<std::vector<Capsule>> steps_;  ///< [j][part]
};

/// Outcome of one re-timed plan's check.
struct PlanCheckResult {
  bool pass = true;
  int k_fail = -1;  ///< the first failing sample
  /// k_fail * dt: time from now to the predicted conflict [s]; +infinity when it passes.
  double t_c = std::numeric_limits<double>::infinity();
  double t_window_begin = 0.0, t_window_end = 0.0;  ///< W_k of the failing sample [s]
  /// min over checked samples of D_k - required [m] (a lower bound where the distance was
  /// only bounded; exact at the failing sample)
  double margin_min = std::numeric_limits<double>::infinity();
  WindowHit hit;  ///< where the failing sample's distance was attained
  /// Samples that failed the check of 3.4 and passed as leaving the regions (leave_regions).
  int samples_leaving = 0;
};

/// The check of safety.md 3.4 for one re-timing, samples at regions.step_dt() from t_now.
PlanCheckResult CheckRetimedPlan(const PlanPreview& plan, double alpha_target, double t_now,
                                 const RegionTimeline& regions, const PlanCheckOptions& options);

/// alpha_pred of safety.md 4.2 with the checks that decided it.
struct PredictionSpeedScale {
  double alpha_pred = 0.0;  ///< largest passing candidate; 0 if none passes
  PlanCheckResult full;     ///< the check at alpha = 1 (its t_c is the logged t_c)
  PlanCheckResult slowest;  ///< the check of the smallest candidate tried
  int candidates_checked = 0;
};

/// Tries kPredictionSpeedCandidates largest first and stops at the first that passes, then
/// bisects options.refine_steps times between it and the failing candidate above it (our
/// refinement of 4.2: alpha_pred is then within 1/8 of a candidate step of the largest passing
/// speed; 0 still means that no candidate passes).
PredictionSpeedScale CalcPredictionSpeedScale(const PlanPreview& plan, double t_now,
                                              const RegionTimeline& regions,
                                              const PlanCheckOptions& options);

/// How long a conflict lasts (safety.md 5's "time until the conflict clears") [s]: the smallest
/// delay d, a whole number of region steps in [0, max_delay], for which the plan re-timed at
/// alpha from the robot's current state and started at t_now + d passes 3.4; +infinity if none
/// does. What the robot does until then is not modelled: this says when the way is clear, it is
/// not a plan.
double CalcConflictClearTime(const PlanPreview& plan, double alpha, double t_now,
                             const RegionTimeline& regions, const PlanCheckOptions& options,
                             double max_delay);

}  // namespace foresight::sim
