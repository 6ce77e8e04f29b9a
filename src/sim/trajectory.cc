// Implementation of foresight/sim/trajectory.h.
#include "foresight/sim/trajectory.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "foresight/predictor/error.h"
#include "numeric.h"

namespace foresight::sim {

namespace {

// Peak |sigma'| and |sigma''| of the rest-to-rest quintic 10 u^3 - 15 u^4 + 6 u^5 on [0, 1].
constexpr double kQuinticPeakRate = 1.875;
const double kQuinticPeakAcceleration = 10.0 / std::sqrt(3.0);
// Two joint positions closer than this are the same waypoint [rad].
constexpr double kSamePositionTolerance = 1e-9;
// Path velocities below this count as rest when bounding the braking rate [rad/s].
constexpr double kRestPathVelocity = 1e-9;

bool CheckVector(const Eigen::VectorXd& v, const char* name, int n, bool positive,
                 std::string* error) {
  std::ostringstream out;
  if (v.size() != n) {
    out << "TrajectoryOptions::" << name << " has " << v.size() << " entries, expected " << n;
  } else {
    for (int j = 0; j < n; ++j) {
      if (!(std::isfinite(v(j)) && (positive ? v(j) > 0.0 : v(j) >= 0.0))) {
        out << "TrajectoryOptions::" << name << "(" << j << ") = " << v(j) << "; must be "
            << (positive ? "> 0" : ">= 0");
        break;
      }
    }
  }
  if (out.str().empty()) return true;
  if (error != nullptr) *error = out.str();
  return false;
}

}  // namespace

const char* SegmentProfileToString(SegmentProfile profile) {
  switch (profile) {
    case SegmentProfile::kQuintic:
      return "quintic";
    case SegmentProfile::kTrapezoidal:
      return "trapezoidal";
  }
  FORESIGHT_THROW_UNLESS(false, "unknown SegmentProfile");
  return "";
}

bool StringToSegmentProfile(std::string_view name, SegmentProfile* profile) {
  if (name == "quintic") {
    *profile = SegmentProfile::kQuintic;
  } else if (name == "trapezoidal") {
    *profile = SegmentProfile::kTrapezoidal;
  } else {
    return false;
  }
  return true;
}

bool TrajectoryOptions::IsValid(std::string* error) const {
  const int n = static_cast<int>(dq_max.size());
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = message;
    return false;
  };
  if (n == 0) return fail("TrajectoryOptions::dq_max is empty");
  if (!CheckVector(dq_max, "dq_max", n, true, error) ||
      !CheckVector(ddq_max, "ddq_max", n, true, error) ||
      !CheckVector(ddq_stop, "ddq_stop", n, true, error)) {
    return false;
  }
  if (!(std::isfinite(dwell_time) && dwell_time >= 0.0)) {
    return fail("TrajectoryOptions::dwell_time = " + std::to_string(dwell_time) + "; must be >= 0");
  }
  if (!(std::isfinite(min_segment_duration) && min_segment_duration > 0.0)) {
    return fail("TrajectoryOptions::min_segment_duration = " +
                std::to_string(min_segment_duration) + "; must be > 0");
  }
  if (!(max_alpha_increase_rate > 0.0)) {
    return fail("TrajectoryOptions::max_alpha_increase_rate = " +
                std::to_string(max_alpha_increase_rate) + "; must be > 0");
  }
  if (profile != SegmentProfile::kQuintic && profile != SegmentProfile::kTrapezoidal) {
    return fail("TrajectoryOptions::profile is not a SegmentProfile");
  }
  return true;
}

TrajectoryOptions TrajectoryOptions::ForPanda(double speed_fraction) {
  FORESIGHT_THROW_UNLESS(speed_fraction > 0.0 && speed_fraction <= 1.0,
                         "speed_fraction = " + std::to_string(speed_fraction));
  Eigen::VectorXd dq_max(7), ddq_max(7);
  dq_max << 2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61;  // safety.md 9.1 [rad/s]
  ddq_max << 15, 7.5, 10, 12.5, 15, 20, 20;                // [rad/s^2]
  TrajectoryOptions options;
  options.dq_max = speed_fraction * dq_max;
  options.ddq_max = speed_fraction * ddq_max;
  options.ddq_stop = 0.5 * ddq_max;  // safety.md 6: 50% of ddq_max
  return options;
}

Trajectory::Trajectory(const Eigen::VectorXd& q_start, std::vector<Eigen::VectorXd> waypoints,
                       const TrajectoryOptions& options)
    : options_(options), q_start_(q_start), waypoints_(std::move(waypoints)) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options_.IsValid(&error), error);
  const int n = static_cast<int>(options_.dq_max.size());
  FORESIGHT_THROW_UNLESS(q_start_.size() == n, "q_start has " + std::to_string(q_start_.size()) +
                                                   " entries, expected " + std::to_string(n));
  FORESIGHT_THROW_UNLESS(q_start_.allFinite(), "q_start is not finite");
  FORESIGHT_THROW_UNLESS(!waypoints_.empty(), "no waypoints");
  for (size_t i = 0; i < waypoints_.size(); ++i) {
    FORESIGHT_THROW_UNLESS(waypoints_[i].size() == n && waypoints_[i].allFinite(),
                           "waypoint " + std::to_string(i) + " has " +
                               std::to_string(waypoints_[i].size()) +
                               " entries or is not finite; expected " + std::to_string(n));
  }
  const int num_waypoints = static_cast<int>(waypoints_.size());

  // One nominal cycle from w_0: w_0 -> w_1, dwell, ..., w_{n-1} -> w_0, dwell.
  double s = 0.0;
  auto push_cycle = [&](Segment segment) {
    segment.s_begin = s;
    s += segment.duration;
    nominal_cycle_.push_back(std::move(segment));
  };
  const int last = options_.cyclic ? num_waypoints : num_waypoints - 1;
  for (int i = 1; i <= last; ++i) {
    const int goal = i % num_waypoints;
    Segment move = MakeRestToRest(waypoints_[i - 1], waypoints_[goal]);
    move.goal = goal;
    move.ends_cycle = options_.cyclic ? goal == 0 : i == last;
    push_cycle(std::move(move));
    if (options_.dwell_time > 0.0) push_cycle(MakeDwell(waypoints_[goal]));
  }
  cycle_duration_ = s;

  // The queue: the approach to w_0 if needed, then one cycle.
  s = 0.0;
  if ((q_start_ - waypoints_[0]).cwiseAbs().maxCoeff() > kSamePositionTolerance ||
      nominal_cycle_.empty()) {
    Segment approach = MakeRestToRest(q_start_, waypoints_[0]);
    approach.goal = 0;
    approach.ends_cycle = !options_.cyclic && nominal_cycle_.empty();
    approach.s_begin = 0.0;
    s = approach.duration;
    segments_.push_back(std::move(approach));
    if (options_.dwell_time > 0.0) {
      Segment dwell = MakeDwell(waypoints_[0]);
      dwell.s_begin = s;
      s += dwell.duration;
      segments_.push_back(std::move(dwell));
    }
  }
  for (const Segment& segment : nominal_cycle_) {
    Segment copy = segment;
    copy.s_begin += s;
    segments_.push_back(std::move(copy));
  }
  if (options_.cyclic) AppendCycle();
}

Trajectory::Segment Trajectory::MakeRestToRest(const Eigen::VectorXd& q_a,
                                               const Eigen::VectorXd& q_b) const {
  const Eigen::VectorXd delta = q_b - q_a;
  const Eigen::ArrayXd h = delta.cwiseAbs().array();
  if (options_.profile == SegmentProfile::kQuintic) {
    // The shortest T with 1.875 |h| / T <= dq_max and 5.77 |h| / T^2 <= ddq_max per joint.
    const double t_velocity = (kQuinticPeakRate * h / options_.dq_max.array()).maxCoeff();
    const double t_acceleration =
        (kQuinticPeakAcceleration * h / options_.ddq_max.array()).sqrt().maxCoeff();
    const double duration = std::max({t_velocity, t_acceleration, options_.min_segment_duration});
    return MakeQuintic(q_a, Eigen::VectorXd::Zero(q_a.size()), q_b, duration);
  }
  // Trapezoid in the normalised coordinate sigma in [0, 1]: the largest rate and acceleration
  // of sigma that keep every joint within its limits.
  Segment segment;
  segment.profile = SegmentProfile::kTrapezoidal;
  segment.q_from = q_a;
  segment.delta = delta;
  double rate = kInfinity;
  double acceleration = kInfinity;
  for (int j = 0; j < h.size(); ++j) {
    if (h(j) > 0.0) {
      rate = std::min(rate, options_.dq_max(j) / h(j));
      acceleration = std::min(acceleration, options_.ddq_max(j) / h(j));
    }
  }
  double blend = 0.0;
  double duration = 0.0;
  double peak = 0.0;
  if (!std::isfinite(rate)) {  // no motion
    duration = options_.min_segment_duration;
    blend = 0.5 * duration;
    peak = 1.0 / (duration - blend);
  } else if (rate * rate / acceleration >= 1.0) {  // triangular: the peak rate is never reached
    blend = 1.0 / std::sqrt(acceleration);
    duration = 2.0 * blend;
    peak = acceleration * blend;
  } else {
    blend = rate / acceleration;
    duration = blend + 1.0 / rate;
    peak = rate;
  }
  if (duration < options_.min_segment_duration) {  // stretch time
    const double k = options_.min_segment_duration / duration;
    duration *= k;
    blend *= k;
    peak /= k;
  }
  segment.duration = duration;
  segment.blend_time = blend;
  segment.peak_rate = peak;
  return segment;
}

Trajectory::Segment Trajectory::MakeQuintic(const Eigen::VectorXd& q_a, const Eigen::VectorXd& v_a,
                                            const Eigen::VectorXd& q_b, double duration) const {
  // q(u) = c0 + c1 u + ... + c5 u^5 with q(0) = q_a, q'(0) = v_a, q''(0) = 0 and q(T) = q_b,
  // q'(T) = q''(T) = 0.
  const double t = duration;
  const Eigen::VectorXd h = q_b - q_a;
  Segment segment;
  segment.profile = SegmentProfile::kQuintic;
  segment.duration = duration;
  segment.coefficients.setZero(q_a.size(), 6);
  segment.coefficients.col(0) = q_a;
  segment.coefficients.col(1) = v_a;
  segment.coefficients.col(3) = (20.0 * h - 12.0 * t * v_a) / (2.0 * std::pow(t, 3));
  segment.coefficients.col(4) = (-30.0 * h + 16.0 * t * v_a) / (2.0 * std::pow(t, 4));
  segment.coefficients.col(5) = (12.0 * h - 6.0 * t * v_a) / (2.0 * std::pow(t, 5));
  return segment;
}

Trajectory::Segment Trajectory::MakeDwell(const Eigen::VectorXd& q) const {
  Segment segment = MakeQuintic(q, Eigen::VectorXd::Zero(q.size()), q, options_.dwell_time);
  segment.goal = -1;
  return segment;
}

void Trajectory::AppendCycle() {
  const double s0 = segments_.empty() ? 0.0 : segments_.back().s_begin + segments_.back().duration;
  for (const Segment& segment : nominal_cycle_) {
    Segment copy = segment;
    copy.s_begin += s0;
    segments_.push_back(std::move(copy));
  }
}

const Trajectory::Segment* Trajectory::FindSegment(double s, double* u) const {
  FORESIGHT_DEMAND(!segments_.empty());
  const Segment& back = segments_.back();
  const double end = back.s_begin + back.duration;
  if (s >= end) {
    if (!options_.cyclic || nominal_cycle_.empty()) {
      *u = back.duration;
      return &back;
    }
    // Beyond the queue the nominal cycle repeats from w_0 (the queue always ends there).
    const double s_cycle = std::fmod(s - end, cycle_duration_);
    for (const Segment& segment : nominal_cycle_) {
      if (s_cycle < segment.s_begin + segment.duration) {
        *u = std::max(0.0, s_cycle - segment.s_begin);
        return &segment;
      }
    }
    *u = nominal_cycle_.back().duration;
    return &nominal_cycle_.back();
  }
  for (const Segment& segment : segments_) {
    if (s < segment.s_begin + segment.duration) {
      *u = std::clamp(s - segment.s_begin, 0.0, segment.duration);
      return &segment;
    }
  }
  *u = back.duration;
  return &back;
}

void Trajectory::Evaluate(double s, Eigen::VectorXd* q, Eigen::VectorXd* dq,
                          Eigen::VectorXd* ddq) const {
  double u = 0.0;
  const Segment& segment = *FindSegment(s, &u);
  if (segment.profile == SegmentProfile::kQuintic) {
    const Eigen::MatrixXd& c = segment.coefficients;
    if (q != nullptr) {
      *q = c.col(0) +
           u * (c.col(1) + u * (c.col(2) + u * (c.col(3) + u * (c.col(4) + u * c.col(5)))));
    }
    if (dq != nullptr) {
      *dq = c.col(1) +
            u * (2.0 * c.col(2) + u * (3.0 * c.col(3) + u * (4.0 * c.col(4) + u * 5.0 * c.col(5))));
    }
    if (ddq != nullptr) {
      *ddq = 2.0 * c.col(2) + u * (6.0 * c.col(3) + u * (12.0 * c.col(4) + u * 20.0 * c.col(5)));
    }
    return;
  }
  const double tb = segment.blend_time;
  const double t = segment.duration;
  const double peak = segment.peak_rate;
  const double acc = peak / tb;
  double sigma = 0.0;
  double rate = 0.0;
  double accel = 0.0;
  if (u < tb) {
    sigma = 0.5 * acc * u * u;
    rate = acc * u;
    accel = acc;
  } else if (u <= t - tb) {
    sigma = 0.5 * peak * tb + peak * (u - tb);
    rate = peak;
  } else {
    const double r = t - u;
    sigma = 1.0 - 0.5 * acc * r * r;
    rate = acc * r;
    accel = -acc;
  }
  if (q != nullptr) *q = segment.q_from + sigma * segment.delta;
  if (dq != nullptr) *dq = rate * segment.delta;
  if (ddq != nullptr) *ddq = accel * segment.delta;
}

Eigen::VectorXd Trajectory::CalcPosition(double s) const {
  Eigen::VectorXd q;
  Evaluate(s, &q, nullptr, nullptr);
  return q;
}

Eigen::VectorXd Trajectory::CalcPathVelocity(double s) const {
  Eigen::VectorXd dq;
  Evaluate(s, nullptr, &dq, nullptr);
  return dq;
}

Eigen::VectorXd Trajectory::CalcPathAcceleration(double s) const {
  Eigen::VectorXd ddq;
  Evaluate(s, nullptr, nullptr, &ddq);
  return ddq;
}

double Trajectory::CalcMaxSpeedScaleDecreaseRate(double s) const {
  const Eigen::VectorXd dq = CalcPathVelocity(s);
  double rate = kInfinity;
  for (int j = 0; j < dq.size(); ++j) {
    const double v = std::abs(dq(j));
    if (v > kRestPathVelocity) rate = std::min(rate, options_.ddq_stop(j) / v);
  }
  return rate;
}

double Trajectory::CalcStopTime(double s, double alpha) const {
  const double rate = CalcMaxSpeedScaleDecreaseRate(s);
  if (!(alpha > 0.0) || !std::isfinite(rate) || !(rate > 0.0)) return 0.0;
  return alpha / rate;
}

double Trajectory::Advance(double alpha_command, double dt) {
  FORESIGHT_THROW_UNLESS(dt >= 0.0, "dt = " + std::to_string(dt));
  FORESIGHT_THROW_UNLESS(!std::isnan(alpha_command), "alpha_command is NaN");
  const double target = std::clamp(alpha_command, 0.0, 1.0);
  if (dt == 0.0) return alpha_;
  if (target > alpha_) {
    alpha_ = std::min(target, alpha_ + options_.max_alpha_increase_rate * dt);
  } else {
    alpha_ = std::max(target, alpha_ - CalcMaxSpeedScaleDecreaseRate() * dt);
  }
  s_ += alpha_ * dt;
  elapsed_ += dt;
  // Retire finished segments (a non-cyclic task keeps its last one to rest on).
  while (!segments_.empty()) {
    const Segment& front = segments_.front();
    if (s_ < front.s_begin + front.duration) break;
    if (segments_.size() == 1) {
      if (front.ends_cycle && !options_.cyclic && cycle_times_.empty()) {
        cycle_times_.push_back(elapsed_);
      }
      break;
    }
    if (front.ends_cycle) cycle_times_.push_back(elapsed_);
    segments_.pop_front();
    if (options_.cyclic && segments_.size() < nominal_cycle_.size() + 1) AppendCycle();
  }
  return alpha_;
}

bool Trajectory::finished() const {
  if (options_.cyclic) return false;
  const Segment& back = segments_.back();
  return segments_.size() == 1 && s_ >= back.s_begin + back.duration;
}

int Trajectory::current_goal() const {
  if (finished()) return -1;
  for (const Segment& segment : segments_) {
    if (segment.goal >= 0) return segment.goal;
  }
  return -1;
}

void Trajectory::ReplaceCurrentSegment(const std::vector<Eigen::VectorXd>& via_points) {
  FORESIGHT_THROW_UNLESS(!finished(), "the trajectory has finished");
  const int n = num_joints();
  for (size_t i = 0; i < via_points.size(); ++i) {
    FORESIGHT_THROW_UNLESS(via_points[i].size() == n && via_points[i].allFinite(),
                           "via point " + std::to_string(i) + " has " +
                               std::to_string(via_points[i].size()) +
                               " entries or is not finite; expected " + std::to_string(n));
  }
  // The first segment that moves toward a task waypoint, at or after the current one.
  size_t k = 0;
  while (k < segments_.size() && segments_[k].goal < 0) ++k;
  FORESIGHT_THROW_UNLESS(k < segments_.size(), "no segment heads for a waypoint");
  const Segment old = segments_[k];
  Eigen::VectorXd q_from, v_from;
  double s_begin = old.s_begin;
  if (k == 0) {  // moving now: start from the current state
    s_begin = std::max(s_, old.s_begin);
    Evaluate(s_begin, &q_from, &v_from, nullptr);
  } else {  // dwelling: start where the dwell rests
    Evaluate(old.s_begin, &q_from, nullptr, nullptr);
    v_from = Eigen::VectorXd::Zero(n);
  }
  const Eigen::VectorXd& q_goal = waypoints_[old.goal];

  std::vector<Segment> replacement;
  std::vector<Eigen::VectorXd> points = via_points;
  points.push_back(q_goal);
  Eigen::VectorXd q_a = q_from;
  for (size_t i = 0; i < points.size(); ++i) {
    Segment segment;
    if (i == 0 && !v_from.isZero()) {
      // A general quintic from the current path velocity: start from the rest-to-rest time
      // and stretch it until every joint stays within dq_max and ddq_max (checked on a grid).
      const Segment rest = MakeRestToRest(q_a, points[i]);
      double duration = std::max(rest.duration, options_.min_segment_duration);
      for (int attempt = 0; attempt < 40; ++attempt) {
        segment = MakeQuintic(q_a, v_from, points[i], duration);
        bool within = true;
        const Eigen::MatrixXd& c = segment.coefficients;
        for (int g = 0; g <= 64 && within; ++g) {
          const double u = duration * g / 64.0;
          const Eigen::VectorXd dq =
              c.col(1) + u * (2.0 * c.col(2) +
                              u * (3.0 * c.col(3) + u * (4.0 * c.col(4) + u * 5.0 * c.col(5))));
          const Eigen::VectorXd ddq =
              2.0 * c.col(2) + u * (6.0 * c.col(3) + u * (12.0 * c.col(4) + u * 20.0 * c.col(5)));
          // The start velocity is given; only require the rest of the segment not to exceed
          // it or the limits.
          const Eigen::ArrayXd v_limit = options_.dq_max.array().max(v_from.cwiseAbs().array());
          within = (dq.cwiseAbs().array() <= v_limit * (1.0 + 1e-9)).all() &&
                   (ddq.cwiseAbs().array() <= options_.ddq_max.array() * (1.0 + 1e-9)).all();
        }
        if (within) break;
        duration *= 1.1;
      }
    } else {
      segment = MakeRestToRest(q_a, points[i]);
    }
    const bool last = i + 1 == points.size();
    segment.goal = last ? old.goal : -1;
    segment.ends_cycle = last && old.ends_cycle;
    replacement.push_back(std::move(segment));
    q_a = points[i];
  }

  // Splice: segments [0, k) stay, k is replaced, the rest shift in path time.
  std::deque<Segment> spliced(segments_.begin(), segments_.begin() + k);
  double s = s_begin;
  for (Segment& segment : replacement) {
    segment.s_begin = s;
    s += segment.duration;
    spliced.push_back(std::move(segment));
  }
  for (size_t i = k + 1; i < segments_.size(); ++i) {
    Segment segment = segments_[i];
    segment.s_begin = s;
    s += segment.duration;
    spliced.push_back(std::move(segment));
  }
  segments_ = std::move(spliced);
}

}  // namespace foresight::sim
