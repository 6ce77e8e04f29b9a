// A scenario file (scenarios/*.yaml) describes one run: which recording the person replays and
// where they stand, the robot's task, the controller, what to record. Reading validates
// everything before any run starts; each problem is an InputError
// "file:line:col: problem" (1-based) naming the key path, e.g.
//   scenarios/smoke.yaml:7:3: unknown key 'reaction_tme' in controller (known keys: mode, ...)
//
// Layout (optional keys show their defaults; YAML keys equal the field names below, angles in
// degrees carry _deg and are converted to radians by the reader):
//
//   name: smoke                       # optional, default: the file's stem
//   seed: 1                           # optional
//   physics_timestep: 0.002           # optional [s]
//   control_period: 0.01              # optional [s], multiple of physics_timestep
//   data:
//     subject: S9                     # required
//     action: walking                 # required
//     subaction: 1                    # optional, 1 or 2
//     start_frame: 0                  # optional, archive frame (50 Hz)
//     duration: 3.0                   # required [s]
//     speed: 1.0                      # optional, replay speed in [0.25, 4] (resampled, not
//                                     # skipped; start_frame counts frames of the resampled clip)
//     mirror: false                   # optional, replay the clip mirrored left to right
//   person:
//     position: [1.0, 0.0, 0.0]       # required, X_WH translation [m] (z = 0: on the floor)
//     yaw_deg: 180                    # optional, heading about +z [deg]
//     apply_root_motion: false        # optional, walk with the recording's root motion
//   robot:
//     base_position: [0, 0, 0.75]     # optional, p_WR [m]
//     waypoints: [[0.5, 0.2, 0.95], [0.5, -0.2, 0.95]]  # required, >= 2 TCP positions p_WE [m]
//     joint_speed_fraction: 0.5       # optional, of the Panda's dq_max and ddq_max, (0, 1]
//     profile: quintic                # optional, quintic | trapezoidal
//     dwell_time: 0.2                 # optional, rest at each waypoint [s]
//   controller:
//     mode: reactive                  # optional, none | reactive | constant_velocity | gp | oracle
//     ...                             # optional, every SsmOptions field (ssm.h) and every
//                                     # PredictiveOptions field (controller.h)
//   recording:
//     video: true                     # optional
//     camera: overview                # optional
//     width: 640                      # optional [px]
//     height: 480                     # optional [px]
//     fps: 25                         # optional [1/s]
//     overlay: true                   # optional, text overlay of d, alpha and state
//     regions: true                   # optional, draw the predicted regions at 0.4/1/2 s
//   predictor:                        # optional section, every key optional
//     forecaster: gp                  # gp | none (none: no prediction)
//     model: ""                       # empty: the committed default models/p1_6d.fsgp
//     samples: 200                    # occupancy samples per update, [1, 10000]
//     sampling: coherent              # coherent | independent
//     update_period: 0.04             # [s], a multiple of control_period, <= 1
//     kappa: 2.80                     # region radius factor on sigma (safety.md 3.2), (0, 10]
//     root_motion: true               # forecast the root's motion (false: frozen)
//     occupancy: linearized           # linearized | sampled (samples, sampling)
//     root_model: auto                # auto | learned | constant_velocity (root_motion.h)
//     root_acceleration_sd: 0.5       # [m/s^2] its unmodelled acceleration, [0, 10]
//     calibration: []                 # c_k >= 1 on kappa sigma: [] (1), [c] or 50 values
//   sensing:                          # optional section: what the predictor and controller see
//     latency: 0.0                    # [s] age of the newest observation, multiple of 0.04
//     dropout: 0.0                    # probability a 25 Hz observation is lost (held), [0, 0.9]
//   vary:                             # optional section: draws from the seed (each optional)
//     clips:                          # replace data.subject/action/subaction, one drawn
//       - {subject: S9, action: walking, subaction: 1}
//     start_frame: [0, 400]           # replaces data.start_frame, a whole frame in the range
//     position_x: [0.9, 1.2]          # replaces person.position's x [m]
//     position_y: [-0.2, 0.2]         # ... its y [m]
//     yaw_deg: [160, 200]             # replaces person.yaw_deg [deg]
//     speed: [0.8, 1.2]               # replaces data.speed
//     mirror: 0.5                     # probability that data.mirror is drawn true
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "foresight/predictor/forecast.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/controller.h"
#include "foresight/sim/trajectory.h"

namespace foresight::sim {

/// Which part of which recording the person replays.
struct DataSourceOptions {
  SequenceId sequence;    ///< subject ("S9"), action ("walking"), subaction (1 or 2)
  int start_frame = 0;    ///< first frame (50 Hz) of the replayed clip (speed applied), >= 0
  double duration = 0.0;  ///< run length [s], > 0
  double speed = 1.0;     ///< replay speed, [0.25, 4]: the clip resampled (WarpMotion)
  bool mirror = false;    ///< replay the clip mirrored left to right (MirrorMotion)
};

inline constexpr double kMinReplaySpeed = 0.25;
inline constexpr double kMaxReplaySpeed = 4.0;

/// The recording a run replays: the archive clip mirrored (data.mirror), then time-warped
/// (data.speed); the clip itself when neither is set.
Motion ReplayedMotion(Motion clip, const DataSourceOptions& data);

/// Where the person stands: X_WH = translation `position`, rotation yaw about +z.
struct PersonOptions {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< p_WH of the start pose's root [m]
  double yaw = 0.0;                                    ///< heading about +z [rad] (YAML: yaw_deg)
  bool apply_root_motion = false;  ///< replay the recording's root translation and heading
};

/// The robot and its pick-and-place task.
struct RobotTaskOptions {
  Eigen::Vector3d base_position{0.0, 0.0, 0.75};  ///< p_WR, the base on the table top [m]
  std::vector<Eigen::Vector3d> waypoints;         ///< (>= 2) TCP positions p_WE [m]
  double joint_speed_fraction = 0.5;  ///< of dq_max and ddq_max used to time segments, (0, 1]
  SegmentProfile profile = SegmentProfile::kQuintic;
  double dwell_time = 0.2;  ///< rest at each waypoint [s], >= 0
};

/// What a run records.
struct RecordingOptions {
  bool video = true;
  std::string camera = "overview";  ///< a named camera of the work cell
  int width = 640;                  ///< [px], 16..4096, even (yuv420p)
  int height = 480;                 ///< [px], 16..4096, even
  double fps = 25.0;                ///< [1/s], (0, 120]
  bool overlay = true;              ///< draw d, alpha and controller state as text
  bool regions = true;              ///< draw the predicted part regions at 0.4, 1.0 and 2.0 s
};

/// Which forecaster feeds HumanOccupancy::predicted.
enum class ForecasterKind {
  kNone,  ///< no prediction
  kGp,    ///< the trained GP predictor (MotionPredictor) of `model`
};
const char* ForecasterKindToString(ForecasterKind kind);  ///< "none", "gp"
bool StringToForecasterKind(std::string_view name, ForecasterKind* kind);

/// The human-motion predictor of a run (prediction.h turns its output into regions).
struct PredictorOptions {
  ForecasterKind forecaster = ForecasterKind::kGp;
  /// Model file; empty = the committed default (DefaultModelPath()). A relative path resolves
  /// against the current directory, then against the source tree (ResolveModelPath).
  std::string model;
  /// "linearized" (CalcOccupancyLinearized, the default: 20x faster, the same coverage) or
  /// "sampled" (CalcOccupancy from `samples` draws).
  std::string occupancy = "linearized";
  int samples = 200;                                ///< occupancy samples, [1, 10000]
  SamplingMode sampling = SamplingMode::kCoherent;  ///< how futures are drawn
  double update_period = 0.04;                      ///< [s], multiple of control_period
  double kappa = 2.80;                              ///< safety.md 3.2, (0, 10]
  bool root_motion = true;                          ///< forecast the root; false: root frozen
  /// "auto" (the model's learned root forecaster if it has one, else constant velocity),
  /// "learned" (an error for a model without one) or "constant_velocity" (ApplyRootMotion).
  std::string root_model = "auto";
  double root_acceleration_sd = 0.5;  ///< [m/s^2], [0, 10]
  /// Per-step calibration factors c_k >= 1 of the regions (safety.md 3.3): empty (1 at every
  /// step), one value for every step, or one per predicted step.
  std::vector<double> calibration;
};

/// Z_d from sensing.position_noise: the 95 % radius of a 3-D Gaussian is 2.80 sd per axis.
inline constexpr double kPositionNoiseKappa = 2.80;

/// What the predictor and the controller observe of the person (never the ground truth the
/// metrics use), at the replay's 25 Hz.
struct SensingOptions {
  double latency = 0.0;  ///< the newest observation is this old [s], a multiple of 0.04, [0, 1]
  /// Probability that a 25 Hz observation is lost, [0, 0.9]: the last one received is held and
  /// its age grows (drawn from the seed; the first frame always arrives).
  double dropout = 0.0;
  /// Per-axis standard deviation of the observed joint positions [m], [0, 0.2]: each observed
  /// keyframe's joints (and with the root joint, the root pose) are offset by draws from the
  /// seed (sensing.h). Unless controller.human_uncertainty is set, Z_d becomes
  /// max(0.02, 2.80 sd), the 95 % radius of that noise.
  double position_noise = 0.0;
  bool empty() const { return latency == 0.0 && dropout == 0.0 && position_noise == 0.0; }
};

/// A closed interval [lo, hi] to draw from uniformly (lo == hi: that value).
struct DrawRange {
  double lo = 0.0, hi = 0.0;
};

/// Ranges and lists the run draws from with the scenario's seed (DrawScenarioVariations),
/// replacing the fixed values; each is optional. The resolved scenario.yaml of a run holds the
/// values drawn, not the ranges.
struct ScenarioVariations {
  std::vector<SequenceId> clips;         ///< replaces data's subject/action/subaction
  std::optional<DrawRange> start_frame;  ///< archive frames (50 Hz), rounded to whole frames
  std::optional<DrawRange> position_x;   ///< person.position.x [m]
  std::optional<DrawRange> position_y;   ///< person.position.y [m]
  std::optional<DrawRange> yaw;          ///< person.yaw [rad] (YAML: yaw_deg, in degrees)
  std::optional<DrawRange> speed;        ///< data.speed, within [0.25, 4]
  std::optional<double> mirror;          ///< probability of data.mirror = true, [0, 1]
  // What the sensing observes (sensing.*, within the fixed keys' ranges):
  std::optional<DrawRange> latency;         ///< [s], a whole number of 25 Hz frames is drawn
  std::optional<DrawRange> dropout;         ///< probability, [0, 0.9]
  std::optional<DrawRange> position_noise;  ///< [m], [0, 0.2]
  /// The scenario does not set controller.human_uncertainty: Z_d is derived from the drawn
  /// position_noise (max(Z_d, 2.80 sd)), and the written YAML leaves Z_d out while undrawn.
  bool derive_human_uncertainty = false;
  bool empty() const {
    return clips.empty() && !start_frame && !position_x && !position_y && !yaw && !speed &&
           !mirror && !latency && !dropout && !position_noise;
  }
};

/// One run, fully resolved (defaults filled in).
struct Scenario {
  std::filesystem::path source;  ///< the file it was read from (empty if built in code)
  std::string name;              ///< default: the file's stem
  std::uint64_t seed = 1;
  double physics_timestep = 0.002;  ///< [s], (0, 0.01]
  double control_period = 0.01;     ///< [s], a multiple of physics_timestep, <= 0.1
  DataSourceOptions data;
  PersonOptions person;
  RobotTaskOptions robot;
  ControllerOptions controller;
  RecordingOptions recording;
  PredictorOptions predictor;
  ScenarioVariations vary;  ///< empty once drawn (DrawScenarioVariations)
  SensingOptions sensing;
};

/// Reads and validates a scenario file. With a non-empty data_root, also checks that the
/// recording exists there (FindSequenceFile).
/// @throws InputError "file:line:col: problem" for a YAML syntax error, an unknown key (listing
///   the known keys), a wrong type, a missing required field, an out-of-range value or a
///   missing recording; "file: cannot read ..." if the file cannot be read
Scenario ReadScenario(const std::filesystem::path& path,
                      const std::filesystem::path& data_root = {});
/// The same from text; path_for_errors names it in messages and gives the default name.
Scenario ParseScenario(const std::string& yaml_text, const std::filesystem::path& path_for_errors,
                       const std::filesystem::path& data_root = {});

/// The scenario with every range and list of `vary` drawn from a generator seeded with
/// scenario.seed alone (the same seed gives the same person, clip and placement; the order of
/// the draws is fixed: clip, start frame, x, y, yaw, speed, mirror) and `vary` cleared.
Scenario DrawScenarioVariations(const Scenario& scenario);

/// The resolved scenario as YAML (every key, defaults included; yaw written as yaw_deg).
/// ParseScenario(WriteScenarioYaml(s)) reproduces s (except `source`).
std::string WriteScenarioYaml(const Scenario& scenario);

}  // namespace foresight::sim
