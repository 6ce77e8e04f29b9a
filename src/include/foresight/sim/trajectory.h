// The robot's joint-space task trajectory: smooth segments through waypoints, parameterised by
// path time s [s], and advanced by ds = alpha * dt with alpha in [0, 1] from the safety
// controller (time scaling: the geometric path never changes with alpha, safety.md 4).
//
// Every segment goes from rest to rest along the straight joint-space line between two
// waypoints, q(s) = q_a + (q_b - q_a) sigma(s / T), with a quintic sigma (zero velocity and
// acceleration at both ends) or a trapezoidal velocity profile; a rerouted segment may start
// with the current path velocity (a general quintic). Segment durations T are the shortest that
// keep every joint within dq_max and ddq_max at alpha = 1.
//
// Cyclic tasks repeat waypoints w_0 -> w_1 -> ... -> w_{n-1} -> w_0; each return to w_0 is a
// completed cycle. If q_start is not w_0 an approach segment to w_0 comes first.
//
//   Trajectory trajectory(q_start, waypoints, TrajectoryOptions::ForPanda(0.5));
//   trajectory.Advance(controller_output.alpha, dt);
//   q_command = trajectory.position();
#pragma once

#include <Eigen/Core>
#include <deque>
#include <string>
#include <string_view>
#include <vector>

namespace foresight::sim {

/// Shape of a rest-to-rest segment.
enum class SegmentProfile { kQuintic, kTrapezoidal };
const char* SegmentProfileToString(SegmentProfile profile);  ///< "quintic", "trapezoidal"
bool StringToSegmentProfile(std::string_view name, SegmentProfile* profile);

/// Timing and braking limits, per joint (all vectors have the robot's joint count N).
struct TrajectoryOptions {
  SegmentProfile profile = SegmentProfile::kQuintic;
  Eigen::VectorXd dq_max;    ///< (N) joint speed used to time segments at alpha = 1 [rad/s]
  Eigen::VectorXd ddq_max;   ///< (N) joint acceleration used to time segments [rad/s^2]
  Eigen::VectorXd ddq_stop;  ///< (N) braking deceleration of a protective stop [rad/s^2]
  double dwell_time = 0.0;   ///< rest at every task waypoint (pick/place) [s]
  double min_segment_duration = 0.05;  ///< [s], > 0
  bool cyclic = true;                  ///< repeat the waypoints forever
  /// Max increase of alpha per second (safety.md 4.3) [1/s]; decreases are bounded by ddq_stop.
  double max_alpha_increase_rate = 0.5;
  /// False with *error like "TrajectoryOptions::ddq_stop(2) = 0; must be > 0".
  bool IsValid(std::string* error) const;

  /// Franka Panda limits of safety.md 9.1: dq_max and ddq_max scaled by speed_fraction in
  /// (0, 1], ddq_stop = 50% of the Panda's ddq_max (safety.md 6).
  static TrajectoryOptions ForPanda(double speed_fraction = 0.5);
};

/// A joint-space path through waypoints, followed with a time-scaled path parameter.
class Trajectory {
 public:
  /// @param[in] q_start (N) joint position at s = 0 [rad]
  /// @param[in] waypoints (>= 1) task joint positions w_i, each of size N [rad]
  /// @throws std::invalid_argument if sizes disagree, options are invalid or a waypoint is
  ///   non-finite
  Trajectory(const Eigen::VectorXd& q_start, std::vector<Eigen::VectorXd> waypoints,
             const TrajectoryOptions& options);

  int num_joints() const { return static_cast<int>(q_start_.size()); }
  const TrajectoryOptions& options() const { return options_; }
  const std::vector<Eigen::VectorXd>& waypoints() const { return waypoints_; }

  /// Current path time s [s] (advances by alpha * dt).
  double path_time() const { return s_; }
  /// Path speed ds/dt actually applied in the last Advance (the rate-limited alpha) [-].
  double path_speed() const { return alpha_; }
  /// Simulation time accumulated by Advance [s].
  double elapsed_time() const { return elapsed_; }

  /// q(s) [rad] for s >= path_time() (earlier s is clamped to the start of the current
  /// segment). Past the queued segments a cyclic task continues with the nominal cycle; a
  /// non-cyclic one rests at its last waypoint.
  Eigen::VectorXd CalcPosition(double s) const;
  /// dq/ds at s [rad/s]: the planned joint velocity at alpha = 1.
  Eigen::VectorXd CalcPathVelocity(double s) const;
  /// d2q/ds2 at s [rad/s^2].
  Eigen::VectorXd CalcPathAcceleration(double s) const;

  Eigen::VectorXd position() const { return CalcPosition(s_); }  ///< q(s) now [rad]
  /// Planned joint velocity now, dq/dt = alpha dq/ds [rad/s].
  Eigen::VectorXd velocity() const { return alpha_ * CalcPathVelocity(s_); }

  /// The fastest decrease of alpha the stop model allows now: min_j ddq_stop_j / |dq_j/ds|
  /// [1/s]; +infinity where the path is at rest.
  double CalcMaxSpeedScaleDecreaseRate() const { return CalcMaxSpeedScaleDecreaseRate(s_); }
  /// The same at path time s (>= path_time()) [1/s].
  double CalcMaxSpeedScaleDecreaseRate(double s) const;
  /// Time to standstill of a protective stop at path time s and path speed alpha, as Advance
  /// executes it (category 2: alpha falls at the stop model's rate at s):
  /// alpha / CalcMaxSpeedScaleDecreaseRate(s) [s]; 0 at rest.
  double CalcStopTime(double s, double alpha) const;

  /// Moves alpha toward alpha_command (clamped to [0, 1]) within the rate limits (increase
  /// max_alpha_increase_rate, decrease CalcMaxSpeedScaleDecreaseRate()), then s += alpha * dt.
  /// Counts completed cycles. Returns the applied alpha.
  /// @throws std::invalid_argument if dt < 0 or alpha_command is NaN
  double Advance(double alpha_command, double dt);

  /// Cycles completed (returns to w_0 after visiting every waypoint).
  int cycles_completed() const { return static_cast<int>(cycle_times_.size()); }
  /// elapsed_time() at which each cycle completed [s].
  const std::vector<double>& cycle_completion_times() const { return cycle_times_; }
  /// True when a non-cyclic trajectory has reached its last waypoint (never for cyclic).
  bool finished() const;
  /// Index of the task waypoint the current segment heads for (-1 once finished).
  int current_goal() const;
  /// Duration of one nominal cycle at alpha = 1, dwell included [s].
  double nominal_cycle_duration() const { return cycle_duration_; }

  /// The reroute hook (safety.md 5): the rest of the current segment is replaced by a path
  /// from the current position through via_points to the same goal waypoint. The first new
  /// segment starts with the current path velocity dq/ds, so the motion stays continuous;
  /// the rest of the task is unchanged. An empty via_points just re-plans straight to the goal.
  /// @throws std::invalid_argument if a via point has the wrong size or the task is finished
  void ReplaceCurrentSegment(const std::vector<Eigen::VectorXd>& via_points);

  /// One piece of the path (public for tests and logs).
  struct Segment {
    double s_begin = 0.0;   ///< path time at its start [s]
    double duration = 0.0;  ///< [s]
    SegmentProfile profile = SegmentProfile::kQuintic;
    /// Quintic: q(u) = sum_k coefficients.col(k) u^k with u in [0, duration] (N x 6).
    Eigen::MatrixXd coefficients;
    /// Trapezoidal: q = q_from + delta * sigma(u), sigma the normalised trapezoid.
    Eigen::VectorXd q_from, delta;
    double blend_time = 0.0;  ///< trapezoid acceleration phase [s]
    double peak_rate = 0.0;   ///< trapezoid peak d(sigma)/du [1/s]
    int goal = -1;            ///< task waypoint index it ends at (-1: a via point or dwell)
    bool ends_cycle = false;  ///< arriving completes a cycle
  };
  /// The queued segments, the current one first.
  const std::deque<Segment>& segments() const { return segments_; }

 private:
  Segment MakeRestToRest(const Eigen::VectorXd& q_a, const Eigen::VectorXd& q_b) const;
  Segment MakeQuintic(const Eigen::VectorXd& q_a, const Eigen::VectorXd& v_a,
                      const Eigen::VectorXd& q_b, double duration) const;
  Segment MakeDwell(const Eigen::VectorXd& q) const;
  void AppendCycle();
  const Segment* FindSegment(double s, double* u) const;
  void Evaluate(double s, Eigen::VectorXd* q, Eigen::VectorXd* dq, Eigen::VectorXd* ddq) const;

  TrajectoryOptions options_;
  Eigen::VectorXd q_start_;
  std::vector<Eigen::VectorXd> waypoints_;
  std::deque<Segment> segments_;
  std::vector<Segment> nominal_cycle_;  ///< one cycle from w_0, s_begin relative to 0
  double cycle_duration_ = 0.0;
  double s_ = 0.0;
  double alpha_ = 1.0;
  double elapsed_ = 0.0;
  std::vector<double> cycle_times_;
};

}  // namespace foresight::sim
