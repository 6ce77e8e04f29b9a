// Implementation of foresight/sim/plan_check.h.
#include "foresight/sim/plan_check.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <optional>

#include "foresight/predictor/error.h"
#include "foresight/sim/panda.h"
#include "numeric.h"

namespace foresight::sim {

namespace {

// Rounding slack when mapping times to steps [-].
constexpr double kStepSlack = 1e-9;

// Rounding slack of "no nearer" (leave_regions) [m].
constexpr double kLeaveTolerance = 1e-9;

// The larger displacement of the two end points between two capsules [m].
double EndDisplacement(const Capsule& a, const Capsule& b) {
  return std::max((a.p0 - b.p0).norm(), (a.p1 - b.p1).norm());
}

// The number of leading capsules fixed to the robot's base (link 0).
size_t NumBaseCapsules() {
  static const size_t n = [] {
    const auto& capsules = PandaCapsules();
    size_t i = 0;
    while (i < capsules.size() && capsules[i].link == 0) ++i;
    for (size_t j = i; j < capsules.size(); ++j) {
      FORESIGHT_THROW_UNLESS(capsules[j].link != 0, "base capsules must come first");
    }
    return i;
  }();
  return n;
}

// The stop from path time s at path speed alpha [s], with the braking rate of its start and of
// where it ends (the rate changes along the path; the smaller one bounds the stop).
double CalcStopTimeBound(const Trajectory& trajectory, double s, double alpha, double t_r) {
  const double t_s = trajectory.CalcStopTime(s, alpha);
  const double s_end = s + alpha * (t_r + 0.5 * t_s);
  return std::max(t_s, trajectory.CalcStopTime(s_end, alpha));
}

// The robot's capsules along a path-accurate stop from path time s at path speed alpha: the
// reaction time at alpha, then the linear braking over T_s (half of alpha T_s), sampled with
// its ends. Computed on first use (most checks never need it).
class StopSweep {
 public:
  static constexpr int kSamples = 4;

  StopSweep(const PlanPreview& plan, double s, double alpha, double t_r, double t_s)
      : plan_(plan), s_(s), length_(alpha * (t_r + 0.5 * t_s)) {}

  // min over the sweep of capsule i's distance to a region [m], exact below `enough` and only
  // known to be >= `enough` above it.
  double CalcDistance(size_t i, const Capsule& region, double enough = kInfinity) {
    if (capsules_[0].empty()) {
      for (int m = 0; m < kSamples; ++m) {
        plan_.CalcCapsules(s_ + length_ * m / (kSamples - 1), &capsules_[m]);
      }
    }
    double best = kInfinity;
    for (const auto& capsules : capsules_) {
      const double bound = CalcCapsuleDistanceLowerBound(capsules[i], region);
      if (bound >= best) continue;
      best = bound >= enough ? bound : CalcCapsuleDistance(capsules[i], region).distance;
      if (best < enough) break;  // the caller needs no more
    }
    return best;
  }

 private:
  const PlanPreview& plan_;
  double s_, length_;
  std::array<std::vector<Capsule>, kSamples> capsules_;
};

}  // namespace

PlanCheckOptions PlanCheckOptions::From(const SsmOptions& ssm,
                                        const PredictiveOptions& predictive) {
  PlanCheckOptions o;
  o.reaction_time = ssm.reaction_time;
  o.robot_uncertainty = ssm.robot_uncertainty;
  o.human_uncertainty = ssm.human_uncertainty;
  o.human_speed = MaxHumanSpeed(ssm);
  o.check_horizon = predictive.check_horizon;
  o.hold_time = predictive.stop_hold;
  o.leave_regions = predictive.leave_regions;
  return o;
}

RegionTimeline::RegionTimeline(const HumanOccupancy& human, const PlanCheckOptions& options)
    : t_observed_(human.t_observed), dt_(human.step_dt), human_speed_(options.human_speed) {
  FORESIGHT_THROW_UNLESS(dt_ > 0.0, "step_dt = " + std::to_string(dt_));
  FORESIGHT_THROW_UNLESS(static_cast<int>(human.current.size()) == kNumHumanParts,
                         std::to_string(human.current.size()) + " observed part capsules");
  steps_.reserve(human.predicted.size() + 1);
  steps_.push_back(human.current);
  for (size_t k = 0; k < human.predicted.size(); ++k) {
    FORESIGHT_THROW_UNLESS(static_cast<int>(human.predicted[k].size()) == kNumHumanParts,
                           "predicted step " + std::to_string(k + 1) + " has " +
                               std::to_string(human.predicted[k].size()) + " regions");
    steps_.push_back(human.predicted[k]);
  }
  // The observed pose: sensing uncertainty, and half the motion to the first predicted step as
  // every predicted region carries for its own next step.
  for (int p = 0; p < kNumHumanParts; ++p) {
    Capsule& c = steps_[0][p];
    c.radius += options.human_uncertainty;
    if (steps_.size() > 1) c.radius += 0.5 * EndDisplacement(c, steps_[1][p]);
  }
}

RegionTimeline::Span RegionTimeline::StepRange(double t_a, double t_b) const {
  const int last = last_step();
  const double x_a = (t_a - t_observed_) / dt_, x_b = (t_b - t_observed_) / dt_;
  Span w;
  w.j_a = std::clamp(static_cast<int>(std::floor(x_a + kStepSlack)), 0, last);
  w.j_b = std::clamp(static_cast<int>(std::ceil(x_b - kStepSlack)), w.j_a, last);
  w.growth = human_speed_ * std::max(0.0, t_b - (t_observed_ + last * dt_));
  // An end between two steps takes the interpolated region there (inside the window's
  // bracketing steps, so WindowBounds still bounds it).
  if (w.j_a < last && x_a - w.j_a > kStepSlack) w.f_a = std::min(1.0, x_a - w.j_a);
  if (w.j_b > w.j_a && x_b < last && w.j_b - x_b > kStepSlack) w.f_b = 1.0 - (w.j_b - x_b);
  return w;
}

Capsule RegionTimeline::WindowRegion(const Span& w, int j, int p) const {
  auto lerp = [](const Capsule& a, const Capsule& b, double f) {
    return Capsule::Tapered((1 - f) * a.p0 + f * b.p0, (1 - f) * a.p1 + f * b.p1,
                            (1 - f) * a.radius0() + f * b.radius0(),
                            (1 - f) * a.radius1() + f * b.radius1());
  };
  if (j == w.j_a && w.f_a > 0.0) return lerp(steps_[j][p], steps_[j + 1][p], w.f_a);
  if (j == w.j_b && w.f_b > 0.0) return lerp(steps_[j - 1][p], steps_[j][p], w.f_b);
  Capsule c = steps_[j][p];
  if (j == last_step()) c.radius += w.growth;  // (a taper's ends both grow)
  return c;
}

void RegionTimeline::WindowBounds(const Span& w, std::vector<Capsule>* bounds) const {
  const int last = last_step();
  bounds->resize(kNumHumanParts);
  for (int p = 0; p < kNumHumanParts; ++p) {
    // The capsule on step j_a's segment whose radius covers every step's region of the window
    // (a point of step j's segment is within the end displacement of the matching point of
    // step j_a's segment, by convexity; the interpolated ends lie between their steps).
    const Capsule& base = steps_[w.j_a][p];
    Capsule& bound = (*bounds)[p];
    bound = Capsule{base.p0, base.p1, base.radius};  // plain: a tapered base's thin end is no bound
    for (int j = w.j_a; j <= w.j_b; ++j) {
      const Capsule& c = steps_[j][p];
      const double r = c.radius + (j == last ? w.growth : 0.0);  // only step F grows
      bound.radius = std::max(bound.radius, r + EndDisplacement(c, base));
    }
  }
}

double RegionTimeline::CalcWindowDistance(std::span<const Capsule> robot, double t_a, double t_b,
                                          double enough, WindowHit* hit) const {
  thread_local std::vector<CapsuleVelocity> resting;
  resting.assign(robot.size(), CapsuleVelocity{});
  return CalcMargin(robot, StopReach{resting, 0.0, 0.0}, t_a, t_b, enough, hit);
}

double RegionTimeline::CalcWindowMargin(std::span<const Capsule> robot, const StopReach& reach,
                                        double t_a, double t_b, WindowHit* hit) const {
  return CalcMargin(robot, reach, t_a, t_b, 0.0, hit);
}

double RegionTimeline::CalcMargin(std::span<const Capsule> robot, const StopReach& reach,
                                  double t_a, double t_b, double enough, WindowHit* hit) const {
  FORESIGHT_THROW_UNLESS(reach.velocity.size() == robot.size());
  const Span w = StepRange(t_a, t_b);
  thread_local std::vector<Capsule> bounds;
  WindowBounds(w, &bounds);
  double best = kInfinity;
  WindowHit best_hit;
  for (size_t i = 0; i < robot.size(); ++i) {
    // The link's speed: its faster end point bounds every point of the segment. (The
    // directed speed at the closest point is not a bound: another point of a turning link,
    // or another link, can close in faster.)
    const CapsuleVelocity& v = reach.velocity[i];
    const double reach_max = std::max(v.v0.norm(), v.v1.norm()) * reach.time + reach.margin;
    for (int p = 0; p < kNumHumanParts; ++p) {
      const double m_bound = CalcCapsuleDistance(robot[i], bounds[p]).distance - reach_max;
      if (m_bound >= best) continue;  // cannot lower the minimum
      if (m_bound >= enough) {        // a lower bound is all the caller needs
        best = m_bound;
        best_hit = WindowHit{w.j_a, p, static_cast<int>(i)};
        continue;
      }
      for (int j = w.j_a; j <= w.j_b; ++j) {
        const Capsule c = WindowRegion(w, j, p);
        if (CalcCapsuleDistanceLowerBound(robot[i], c) - reach_max >= best) continue;
        const double m = CalcCapsuleDistance(robot[i], c).distance - reach_max;
        if (m < best) {
          best = m;
          best_hit = WindowHit{j, p, static_cast<int>(i)};
        }
      }
    }
  }
  if (hit != nullptr) *hit = best_hit;
  return best;
}

void RegionTimeline::CalcWindowBounds(double t_a, double t_b, std::vector<Capsule>* bounds) const {
  WindowBounds(StepRange(t_a, t_b), bounds);
}

std::vector<Capsule> RegionTimeline::WindowRegions(double t_a, double t_b) const {
  const Span w = StepRange(t_a, t_b);
  std::vector<Capsule> out;
  for (int j = w.j_a; j <= w.j_b; ++j) {
    for (int p = 0; p < kNumHumanParts; ++p) out.push_back(WindowRegion(w, j, p));
  }
  return out;
}

namespace {

// PlanCheckOptions::leave_regions at sample k, whose capsules are `robot` with stop reach
// `reach` over the window [t_k, t_end] and stop time t_s; `stop_now` is the stop from sample 0.
bool LeavesRegions(const PlanPreview& plan, const RetimedPlan& retimed, int k, double t_s,
                   const RegionTimeline::StopReach& reach, double t_k, double t_end,
                   const RegionTimeline& regions, const PlanCheckOptions& options, size_t fixed,
                   const std::vector<Capsule>& robot, StopSweep* stop_now) {
  StopSweep stop_k(plan, retimed.path_time[k], retimed.alpha[k], options.reaction_time, t_s);
  thread_local std::vector<Capsule> bounds;
  regions.CalcWindowBounds(t_k, t_end, &bounds);
  const std::vector<Capsule> window = regions.WindowRegions(t_k, t_end);  // [step][part]
  for (size_t i = fixed; i < robot.size(); ++i) {
    const CapsuleVelocity& v = reach.velocity[i];
    const double required = std::max(v.v0.norm(), v.v1.norm()) * reach.time + reach.margin;
    for (int p = 0; p < kNumHumanParts; ++p) {
      if (CalcCapsuleDistanceLowerBound(robot[i], bounds[p]) >= required) continue;
      // Step by step, not against the window's union: inside a person's smear over the window the
      // union's distance can stay put while the robot closes in on where the person is now.
      for (size_t r = p; r < window.size(); r += kNumHumanParts) {
        const Capsule& region = window[r];
        if (CalcCapsuleDistanceLowerBound(robot[i], region) >= required ||
            CalcCapsuleDistance(robot[i], region).distance >= required) {
          continue;
        }
        // The pair fails 3.4 at this step: it passes only if stopping at k keeps the capsule
        // no nearer to the region than stopping now.
        const double d_now = stop_now->CalcDistance(i, region) - kLeaveTolerance;
        if (!(stop_k.CalcDistance(i, region, d_now) >= d_now)) return false;
      }
    }
  }
  return true;
}

}  // namespace

PlanCheckResult CheckRetimedPlan(const PlanPreview& plan, double alpha_target, double t_now,
                                 const RegionTimeline& regions, const PlanCheckOptions& options) {
  const double dt = regions.step_dt();
  const int n = 1 + static_cast<int>(std::floor(options.check_horizon / dt + kStepSlack));
  const RetimedPlan retimed = plan.Retime(alpha_target, dt, n);
  const double t_r = options.reaction_time;
  thread_local std::vector<Capsule> robot;
  thread_local std::vector<CapsuleVelocity> velocity;
  // The capsules fixed to the base come first; no speed factor moves them, so a region on them
  // is no reason to slow down (the person touching the base is a contact the metrics count,
  // like one with the table).
  const size_t fixed = NumBaseCapsules();
  std::optional<StopSweep> stop_now;  // leave_regions' reference, built on its first use
  PlanCheckResult result;
  for (int k = 0; k < n; ++k) {
    const double s = retimed.path_time[k];
    const double alpha = retimed.alpha[k];
    plan.CalcCapsuleMotion(s, &robot, &velocity);
    for (CapsuleVelocity& v : velocity) {
      v.v0 *= alpha;
      v.v1 *= alpha;
    }
    const double t_s = CalcStopTimeBound(plan.trajectory(), s, alpha, t_r);
    const RegionTimeline::StopReach reach{velocity, t_r + 0.5 * t_s, options.robot_uncertainty};
    const double t_k = t_now + k * dt;
    const double t_end = t_k + t_r + t_s + options.hold_time;
    WindowHit hit;
    const double margin = regions.CalcWindowMargin(
        std::span<const Capsule>(robot).subspan(fixed),
        {std::span<const CapsuleVelocity>(velocity).subspan(fixed), reach.time, reach.margin}, t_k,
        t_end, &hit);
    if (hit.robot >= 0) hit.robot += static_cast<int>(fixed);
    result.margin_min = std::min(result.margin_min, margin);
    if (!(margin >= 0.0) && options.leave_regions && std::isfinite(margin)) {
      const double s_0 = retimed.path_time[0], alpha_0 = retimed.alpha[0];
      if (!stop_now) {
        stop_now.emplace(plan, s_0, alpha_0, t_r,
                         CalcStopTimeBound(plan.trajectory(), s_0, alpha_0, t_r));
      }
      if (LeavesRegions(plan, retimed, k, t_s, reach, t_k, t_end, regions, options, fixed, robot,
                        &*stop_now)) {
        ++result.samples_leaving;
        continue;
      }
    }
    if (!(margin >= 0.0)) {  // NaN fails too
      result.pass = false;
      result.k_fail = k;
      result.t_c = k * dt;
      result.t_window_begin = t_k;
      result.t_window_end = t_end;
      result.hit = hit;
      return result;
    }
  }
  return result;
}

PredictionSpeedScale CalcPredictionSpeedScale(const PlanPreview& plan, double t_now,
                                              const RegionTimeline& regions,
                                              const PlanCheckOptions& options) {
  PredictionSpeedScale scale;
  double failed = -1.0;  // the smallest candidate that failed so far
  for (size_t i = 0; i < kPredictionSpeedCandidates.size(); ++i) {
    const double alpha = kPredictionSpeedCandidates[i];
    const PlanCheckResult r = CheckRetimedPlan(plan, alpha, t_now, regions, options);
    ++scale.candidates_checked;
    if (i == 0) scale.full = r;
    scale.slowest = r;
    if (r.pass) {
      scale.alpha_pred = alpha;
      break;
    }
    failed = alpha;
  }
  if (scale.alpha_pred <= 0.0 || failed < 0.0) return scale;
  // Refine between the passing candidate and the failing one above it: a conflict at the
  // horizon's edge then costs a few percent of speed, not a whole candidate step, which the
  // slow increase limit (4.3) would take seconds to win back.
  double lo = scale.alpha_pred, hi = failed;
  for (int i = 0; i < options.refine_steps; ++i) {
    const double mid = 0.5 * (lo + hi);
    ++scale.candidates_checked;
    (CheckRetimedPlan(plan, mid, t_now, regions, options).pass ? lo : hi) = mid;
  }
  scale.alpha_pred = lo;
  return scale;
}

double CalcConflictClearTime(const PlanPreview& plan, double alpha, double t_now,
                             const RegionTimeline& regions, const PlanCheckOptions& options,
                             double max_delay) {
  const double dt = regions.step_dt();
  const int n = static_cast<int>(std::floor(max_delay / dt + kStepSlack));
  for (int i = 0; i <= n; ++i) {
    if (CheckRetimedPlan(plan, alpha, t_now + i * dt, regions, options).pass) return i * dt;
  }
  return kInfinity;
}

}  // namespace foresight::sim
