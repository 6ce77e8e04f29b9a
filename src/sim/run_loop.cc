// The pieces of the run loop (run_loop.h).
#include "foresight/sim/run_loop.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <random>
#include <sstream>
#include <stdexcept>

#include "foresight/predictor/error.h"
#include "foresight/sim/humanoid.h"
#include "foresight/sim/ik.h"
#include "foresight/sim/mujoco_eigen.h"
#include "foresight/sim/separation.h"
#include "foresight/sim/ssm.h"
#include "numeric.h"

namespace foresight::sim {
namespace {

// Region colours in the video, one per reported horizon (0.4, 1.0, 2.0 s): green, amber, red,
// translucent (alpha < 0.995 makes mjr_render sort them as transparent, safety.md 8.4). The
// longer horizons' regions are larger and enclose the shorter ones, so they are fainter: the
// overlapping layers of one horizon add up, and the person and the nearer regions must show.
constexpr std::array<std::array<float, 4>, 3> kRegionRgba = {
    {{0.20f, 0.85f, 0.30f, 0.12f}, {0.95f, 0.75f, 0.10f, 0.08f}, {0.90f, 0.20f, 0.20f, 0.05f}}};
// The regions the controller used in this step (its first conflicting stop window), the
// kMaxDrawnUsedRegions of them nearest the robot: magenta, stronger than the forecast's layers
// so that the conflict stands out.
constexpr std::array<float, 4> kUsedRegionRgba = {0.90f, 0.10f, 0.90f, 0.20f};
constexpr size_t kMaxDrawnUsedRegions = 3;
// The closest robot-human pair: an opaque thin cyan line (a capsule of this radius [m]).
constexpr std::array<float, 4> kClosestPairRgba = {0.0f, 0.9f, 1.0f, 1.0f};
constexpr double kClosestPairRadius = 0.005;

// Regions wider than this are not drawn: the 1 s and 2 s regions of a walking person (about 1 m
// and 3 m, mostly the root model's acceleration term) would cover the picture, hide the robot and
// cost tens of ms per frame of translucent fill on llvmpipe. Regions of a person working in place
// stay below it at every horizon. The overlay still gives every horizon's mean region radius. [m]
constexpr double kMaxDrawnRegionRadius = 0.6;

constexpr const char* kLogHeader =
    "t,d,closest_robot_link,closest_human_part,S_p,v_dir,alpha_now,alpha,state,contact,"
    "cycles,pred_age,pred_d_min,alpha_guard,alpha_pred,t_c,fallback,moving,obs_age\n";

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return std::isnan(v) ? "nan" : (v > 0 ? "inf" : "-inf");
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
}

/// The mean radius of the regions at step k (1-based) [m].
double MeanRegionRadius(const PredictionUpdate& u, int k) {
  if (k < 1 || k > static_cast<int>(u.regions.size()) || u.regions[k - 1].empty()) return 0.0;
  double sum = 0.0;
  for (const Capsule& c : u.regions[k - 1]) sum += c.radius;
  return sum / static_cast<double>(u.regions[k - 1].size());
}

ReplayOptions MakeReplayOptions(const Scenario& scenario) {
  ReplayOptions options;
  options.position = scenario.person.position;
  options.yaw = scenario.person.yaw;
  options.apply_root_motion = scenario.person.apply_root_motion;
  return options;
}

SceneOptions MakeSceneOptions(const Scenario& scenario) {
  SceneOptions options;
  options.timestep = scenario.physics_timestep;
  options.p_WR = scenario.robot.base_position;
  options.offscreen_width = std::max(scenario.recording.width, 16);
  options.offscreen_height = std::max(scenario.recording.height, 16);
  return options;
}

std::vector<Eigen::VectorXd> SolveWaypoints(const Scenario& scenario, const Scene& scene) {
  MjDataPtr scratch = scene.MakeScratchData();
  std::vector<Eigen::VectorXd> q_waypoints;
  PandaVector seed = Panda().q_ready;
  for (size_t i = 0; i < scenario.robot.waypoints.size(); ++i) {
    const Eigen::Vector3d& p = scenario.robot.waypoints[i];
    IkResult r = SolveTcpPositionIk(scene, scratch.get(), p, seed);
    if (!r.converged) {
      // A second try from the ready pose, in case the previous solution was a poor seed.
      const IkResult again = SolveTcpPositionIk(scene, scratch.get(), p, Panda().q_ready);
      if (again.position_error < r.position_error) r = again;
    }
    if (r.position_error > 1e-3) {
      std::ostringstream problem;
      problem << "robot.waypoints[" << i << "] = [" << p.x() << ", " << p.y() << ", " << p.z()
              << "] is not reachable by the robot at [" << scenario.robot.base_position.x() << ", "
              << scenario.robot.base_position.y() << ", " << scenario.robot.base_position.z()
              << "] (IK error " << r.position_error << " m)";
      throw InputError(scenario.source, 0, problem.str());
    }
    q_waypoints.push_back(r.q);
    seed = r.q;
  }
  return q_waypoints;
}

Trajectory MakeTrajectory(const Scenario& scenario, const Scene& scene) {
  TrajectoryOptions options = TrajectoryOptions::ForPanda(scenario.robot.joint_speed_fraction);
  options.profile = scenario.robot.profile;
  options.dwell_time = scenario.robot.dwell_time;
  options.cyclic = true;
  options.max_alpha_increase_rate = scenario.controller.ssm.alpha_increase_rate;
  return Trajectory(Panda().q_ready, SolveWaypoints(scenario, scene), options);
}

/// The body part of each bone of HumanBones() (its name where it is a part's name; the torso
/// pieces, hips and clavicles are the torso).
const std::vector<HumanPart>& BonePart() {
  static const std::vector<HumanPart> parts = [] {
    std::vector<HumanPart> out;
    for (const HumanBone& bone : HumanBones()) {
      HumanPart part = HumanPart::kTorso;
      StringToHumanPart(bone.name, &part);
      out.push_back(part);
    }
    return out;
  }();
  return parts;
}

/// Robot capsules in W from the simulated geoms (PandaCapsules() order): MuJoCo keeps a
/// fromto capsule's axis as its local z, centred at geom_xpos, half length size[1].
void CalcRobotCapsules(const Scene& scene, std::vector<Capsule>* capsules) {
  const mjModel* m = scene.model();
  const mjData* d = scene.data();
  const auto& geoms = scene.index().robot_geom;
  capsules->resize(geoms.size());
  for (size_t i = 0; i < geoms.size(); ++i) {
    const int g = geoms[i];
    const Eigen::Vector3d c = PositionFromMj(d->geom_xpos + 3 * g);
    const Eigen::Vector3d z = RotationFromMjMat(d->geom_xmat + 9 * g).col(2);
    const double half = m->geom_size[3 * g + 1];
    (*capsules)[i] = Capsule{c - half * z, c + half * z, m->geom_size[3 * g]};
  }
}

/// End-point velocities of each robot capsule for joint velocities dq: v = J_p(point) dq.
void CalcRobotCapsuleVelocities(const Scene& scene, const std::vector<Capsule>& capsules,
                                const PandaVector& dq, std::vector<double>* jac,
                                std::vector<CapsuleVelocity>* velocity) {
  const mjModel* m = scene.model();
  const mjData* d = scene.data();
  const SceneIndex& index = scene.index();
  jac->resize(3 * m->nv);
  velocity->resize(capsules.size());
  const auto& table = PandaCapsules();
  for (size_t i = 0; i < capsules.size(); ++i) {
    const int body = index.robot_link_body[table[i].link];
    for (int end = 0; end < 2; ++end) {
      const Eigen::Vector3d& p = end == 0 ? capsules[i].p0 : capsules[i].p1;
      mjtNum point[3] = {p.x(), p.y(), p.z()};
      mj_jac(m, d, jac->data(), nullptr, point, body);
      Eigen::Vector3d v = Eigen::Vector3d::Zero();
      for (int j = 0; j < kPandaNumJoints; ++j) {
        const int dof = index.robot_dof[j];
        for (int r = 0; r < 3; ++r) v[r] += (*jac)[r * m->nv + dof] * dq[j];
      }
      (end == 0 ? (*velocity)[i].v0 : (*velocity)[i].v1) = v;
    }
  }
}

/// The robot-human contacts of the last forward pass (dist <= 0) with their body part and the
/// relative speed at the contact point: the robot body's point velocity J_p(p) qvel (the human
/// has no dofs: qvel is the robot's) minus the human bone's, from its frame in the replay at t
/// and t + one physics step (the material point p moves with the bone's parent joint frame).
void SenseContacts(RunState* state) {
  SensedState& sensed = state->sensed;
  sensed.contacts.clear();
  const mjModel* m = state->scene.model();
  const mjData* d = state->scene.data();
  const SceneIndex& index = state->scene.index();
  bool have_next_pose = false;
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    if (con.dist > 0) continue;
    int robot_geom = -1, human_geom = -1;
    if (index.IsRobotGeom(con.geom1) && index.IsHumanGeom(con.geom2)) {
      robot_geom = con.geom1, human_geom = con.geom2;
    } else if (index.IsRobotGeom(con.geom2) && index.IsHumanGeom(con.geom1)) {
      robot_geom = con.geom2, human_geom = con.geom1;
    } else {
      continue;
    }
    const Eigen::Vector3d p = PositionFromMj(con.pos);
    state->jac.resize(3 * m->nv);
    mj_jac(m, d, state->jac.data(), nullptr, con.pos, m->geom_bodyid[robot_geom]);
    Eigen::Vector3d v_robot = Eigen::Vector3d::Zero();
    for (int r = 0; r < 3; ++r) {
      for (int dof = 0; dof < m->nv; ++dof)
        v_robot[r] += state->jac[r * m->nv + dof] * d->qvel[dof];
    }
    const int bone = index.HumanBoneOfGeom(human_geom);
    Eigen::Vector3d v_human = Eigen::Vector3d::Zero();
    HumanPart part = HumanPart::kTorso;
    if (bone >= 0) {
      part = BonePart()[bone];
      const double h = state->scenario.physics_timestep;
      if (!have_next_pose) {
        state->replay.CalcPose(sensed.t + h, &state->scratch_pose);
        have_next_pose = true;
      }
      const int P = HumanBones()[bone].parent_joint;
      const HumanPose& now = sensed.pose;
      const HumanPose& next = state->scratch_pose;
      const Eigen::Vector3d p_next =
          next.p_WJ.col(P) + next.R_WJ[P] * now.R_WJ[P].transpose() * (p - now.p_WJ.col(P));
      v_human = (p_next - p) / h;
    }
    sensed.contacts.push_back(ContactSample{part, (v_robot - v_human).norm()});
  }
}

/// The true human capsules at time j * kHindsightDt (cached; the replay clamps past its end).
const std::vector<Capsule>& TrueHumanAt(RunState* state, int j) {
  j = std::clamp(j, 0, static_cast<int>(state->true_human_grid.size()) - 1);
  if (!state->true_human_grid_ready[j]) {
    state->replay.CalcPose(j * kHindsightDt, &state->scratch_pose);
    state->true_human_grid[j] =
        CalcHumanCapsules(state->scratch_pose.p_WJ, state->scenario.controller.body);
    state->true_human_grid_ready[j] = 1;
  }
  return state->true_human_grid[j];
}

/// CalcHindsightMargin of the step (safety.md 7.2) with the executed stop: the true person at
/// t, every kHindsightDt in (t, t_w) and at t_w = t + T_r + T_s, against the robot's capsules
/// and velocities now, T_s the category-2 braking the trajectory would execute from here.
double CalcStepHindsightMargin(RunState* state) {
  const SsmOptions& ssm = state->scenario.controller.ssm;
  const double t = state->sensed.t;
  const Trajectory& trajectory = state->trajectory;
  const double t_s = trajectory.CalcStopTime(trajectory.path_time(), trajectory.path_speed());
  const double t_w = t + ssm.reaction_time + t_s;
  auto& window = state->hindsight_window;
  size_t n = 0;
  auto append = [&](const std::vector<Capsule>& capsules) {
    if (n == window.size()) window.emplace_back();
    window[n++] = capsules;
  };
  append(state->sensed.human);
  for (int j = static_cast<int>(std::floor(t / kHindsightDt + 1e-9)) + 1;
       j * kHindsightDt < t_w - 1e-9; ++j) {
    append(TrueHumanAt(state, j));
  }
  state->replay.CalcPose(t_w, &state->scratch_pose);
  append(CalcHumanCapsules(state->scratch_pose.p_WJ, state->scenario.controller.body));
  return CalcHindsightMargin(state->sensed.robot, state->sensed.commanded_velocity, t_s,
                             std::span<const std::vector<Capsule>>(window.data(), n), ssm);
}

bool IsFiniteAssessment(const SsmAssessment& a) {
  return !std::isnan(a.min_separation) && !std::isnan(a.max_violation_depth) &&
         !std::isnan(a.max_robot_speed) && !std::isnan(a.protective_separation);
}

/// The extra geoms of a video frame: the forecast's regions at the reported horizons, the
/// regions the controller used, the closest pair.
void DecorateScene(const RunState& state, mjvScene* scn) {
  const RecordingOptions& rec = state.scenario.recording;
  if (rec.regions && state.forecast.have) {
    const PredictionUpdate& u = state.forecast.update;
    const auto horizons = PredictionMetricHorizons();
    std::vector<Capsule> drawn;
    for (size_t h = 0; h < horizons.size() && h < kRegionRgba.size(); ++h) {
      const int k = static_cast<int>(std::lround(horizons[h] / u.occupancy_W.dt));
      if (k < 1 || k > static_cast<int>(u.regions.size())) continue;
      drawn.clear();
      for (const Capsule& c : u.regions[k - 1]) {
        if (c.radius <= kMaxDrawnRegionRadius) drawn.push_back(c);
      }
      AddCapsuleGeoms(scn, RemoveContainedCapsules(drawn), kRegionRgba[h]);
    }
  }
  if (rec.regions && !state.out.regions_used.empty()) {
    // The window's union is many overlapping layers (every step of the window, every part):
    // drawn whole it hides the person. The few regions nearest the robot are the ones that
    // hold it back.
    std::vector<std::pair<double, Capsule>> nearest;
    for (const Capsule& c : RemoveContainedCapsules(state.out.regions_used)) {
      if (c.radius > kMaxDrawnRegionRadius) continue;
      double d = kInfinity;
      for (const Capsule& r : state.sensed.robot)
        d = std::min(d, CalcCapsuleDistance(r, c).distance);
      nearest.emplace_back(d, c);
    }
    const size_t n = std::min(nearest.size(), kMaxDrawnUsedRegions);
    std::partial_sort(nearest.begin(), nearest.begin() + n, nearest.end(),
                      [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<Capsule> drawn;
    for (size_t i = 0; i < n; ++i) drawn.push_back(nearest[i].second);
    AddCapsuleGeoms(scn, drawn, kUsedRegionRgba);
  }
  const SsmAssessment& ssm = state.out.ssm;
  if (rec.overlay && ssm.robot_index >= 0 && ssm.p_W_robot.allFinite() &&
      ssm.p_W_human.allFinite()) {
    const Capsule line{ssm.p_W_robot, ssm.p_W_human, kClosestPairRadius};
    AddCapsuleGeoms(scn, std::span<const Capsule>(&line, 1), kClosestPairRgba);
  }
}

}  // namespace

const char* RunLogHeader() { return kLogHeader; }

// Per keyframe, the newest one observed by then: `latency` frames old, and a dropped frame holds
// the one before (drawn from the seed; the first frame always arrives).
std::vector<int> MakeObservedKeyframes(int num_keyframes, const SensingOptions& sensing,
                                       std::uint64_t seed) {
  const int lag = static_cast<int>(std::lround(sensing.latency / HumanReplay::kKeyframeDt));
  std::mt19937_64 rng(seed ^ 0x5e45e4ULL);
  std::bernoulli_distribution lost(sensing.dropout);
  std::vector<int> received(static_cast<std::size_t>(num_keyframes));
  for (int k = 0; k < num_keyframes; ++k) {
    received[k] = k == 0 || !lost(rng) ? k : received[k - 1];
  }
  std::vector<int> observed(static_cast<std::size_t>(num_keyframes));
  for (int k = 0; k < num_keyframes; ++k) observed[k] = received[std::max(0, k - lag)];
  return observed;
}

NominalTask CalcNominalTask(Trajectory trajectory, int num_steps, double dt) {
  for (int i = 0; i < num_steps; ++i) trajectory.Advance(1.0, dt);
  NominalTask out;
  out.cycles = trajectory.cycles_completed();
  if (out.cycles > 0) out.t_task = trajectory.cycle_completion_times().back();
  out.path_time = trajectory.path_time();
  return out;
}

RunState::RunState(const Scenario& scenario_in, const RunOptions& options_in)
    : scenario(scenario_in),
      options(options_in),
      motion(ReplayedMotion(ReadMotion(options_in.data_root, scenario_in.data.sequence),
                            scenario_in.data)),
      replay(motion, scenario_in.data.start_frame, scenario_in.data.duration,
             MakeReplayOptions(scenario_in)),
      scene(MakeSceneOptions(scenario_in)),
      robot_model(Eigen::Isometry3d(Eigen::Translation3d(scenario_in.robot.base_position))),
      trajectory(MakeTrajectory(scenario_in, scene)),
      safety_metrics(scenario_in.controller.ssm) {
  want_video = scenario.recording.video && !options.no_video;
  if (want_video &&
      mj_name2id(scene.model(), mjOBJ_CAMERA, scenario.recording.camera.c_str()) < 0) {
    throw InputError(scenario.source, 0,
                     "recording.camera '" + scenario.recording.camera +
                         "' is not a camera of the work cell (overview, side, top)");
  }
  controller = MakeSafetyController(scenario.controller);
  if (SelectForecastSource(scenario) != ForecastSource::kNone) {
    forecaster = std::make_unique<RunForecaster>(scenario, motion, replay);
  }

  substeps = std::max(
      1, static_cast<int>(std::lround(scenario.control_period / scenario.physics_timestep)));
  control_dt = substeps * scenario.physics_timestep;
  num_control_steps = static_cast<int>(std::lround(scenario.data.duration / control_dt));
  num_frames = want_video ? ExpectedVideoFrames(scenario) : 0;
  // The scenario reader makes update_period a whole number of control periods.
  update_stride =
      std::max(1, static_cast<int>(std::lround(scenario.predictor.update_period / control_dt)));
  for (const auto& c : PandaCapsules()) capsule_names.push_back(c.name);
  nominal = CalcNominalTask(trajectory, num_control_steps, control_dt);
  observed_keyframe =
      MakeObservedKeyframes(replay.num_keyframes(), scenario.sensing, scenario.seed);
  observation_noise = ObservationNoise(scenario.sensing.position_noise, scenario.seed);

  if (forecaster != nullptr) {
    // The metrics report numbers for every forecaster (Summarize names the real one).
    PredictorOptions metric_options = scenario.predictor;
    metric_options.forecaster = ForecasterKind::kGp;
    prediction_metrics = std::make_unique<PredictionMetrics>(
        metric_options, forecaster->model_path().string(), scenario.data.duration);
    prediction_metrics->SetRootModel(forecaster->root_model_name());
  }
  log_csv = kLogHeader;
  const int grid = static_cast<int>(std::ceil(scenario.data.duration / kHindsightDt)) + 2;
  true_human_grid.resize(grid);
  true_human_grid_ready.assign(grid, 0);

  replay.CalcPose(0.0, &scratch_pose);
  HumanReplay::ApplyToMocap(scene, scratch_pose, scene.mutable_data());
  mj_forward(scene.model(), scene.mutable_data());
}

RunState::~RunState() {
  // A prefetched forecast still running reads the forecaster and the replay: finish it first.
  if (forecast.next.valid()) forecast.next.wait();
}

void StartVideo(RunState* state) {
  if (!state->want_video) return;
  const Scenario& scenario = state->scenario;
  RenderOptions render_options;
  render_options.width = scenario.recording.width;
  render_options.height = scenario.recording.height;
  render_options.camera = scenario.recording.camera;
  state->renderer = std::make_unique<OffscreenRenderer>(state->scene.model(), render_options);
  state->renderer->set_decorator([state](mjvScene* scn) { DecorateScene(*state, scn); });
  VideoOptions video_options;
  video_options.width = scenario.recording.width;
  video_options.height = scenario.recording.height;
  video_options.fps = scenario.recording.fps;
  video_options.ffmpeg = state->options.ffmpeg;
  state->encoder =
      VideoEncoder::Start(state->options.out_dir / "video.mp4", video_options, &state->video_error);
  if (state->encoder == nullptr) {
    std::fprintf(stderr, "error: video disabled: %s (the logs are still written)\n",
                 state->video_error.c_str());
  }
}

// The newest keyframe the sensing delivers by time t.
int ObservedKeyframe(const RunState& state, double t) {
  const int k = std::min(state.replay.num_keyframes() - 1,
                         static_cast<int>(std::floor(t / HumanReplay::kKeyframeDt + 1e-9)));
  return state.observed_keyframe[std::max(0, k)];
}

void Sense(RunState* state) {
  SensedState& s = state->sensed;
  const Scene& scene = state->scene;
  s.t = state->step * state->control_dt;
  state->replay.CalcPose(s.t, &s.pose);
  s.human = CalcHumanCapsules(s.pose.p_WJ, state->scenario.controller.body);
  CalcRobotCapsules(scene, &s.robot);
  CalcRobotCapsuleVelocities(scene, s.robot, scene.robot_dq(), &state->jac, &s.velocity);
  const PandaVector path_velocity =
      state->trajectory.CalcPathVelocity(state->trajectory.path_time());
  CalcRobotCapsuleVelocities(scene, s.robot, path_velocity, &state->jac, &s.nominal_velocity);
  if (state->scenario.sensing.empty()) {
    s.observed_human = s.human;
    s.observation_age = 0.0;
  } else {
    const int k = ObservedKeyframe(*state, s.t);
    thread_local HumanPose observed;
    state->replay.CalcKeyframePose(k, &observed);
    state->observation_noise.Apply(k, &observed);
    s.observed_human = CalcHumanCapsules(observed.p_WJ, state->scenario.controller.body);
    s.observation_age = s.t - k * HumanReplay::kKeyframeDt;
  }
  s.commanded_velocity = s.nominal_velocity;
  const double path_speed = state->trajectory.path_speed();
  for (CapsuleVelocity& v : s.commanded_velocity) {
    v.v0 *= path_speed;
    v.v1 *= path_speed;
  }
  SenseContacts(state);
}

void Predict(RunState* state) {
  ForecastState& f = state->forecast;
  f.updated_this_step = false;
  if (state->forecaster == nullptr || state->step % state->update_stride != 0) return;
  const int index = f.num_attempts++;
  const HumanReplay& replay = state->replay;
  // The newest keyframe observed at t.
  const int k = ObservedKeyframe(*state, state->sensed.t);
  f.updated_this_step = true;
  // This update if it was prefetched for this keyframe; then start the next one.
  std::future<PredictionUpdate> prefetched;
  if (f.next.valid()) {
    if (f.next_index == index && f.next_keyframe == k) {
      prefetched = std::move(f.next);
    } else {
      f.next.wait();  // stale (cannot happen on a regular run): drop it
      f.next = {};
    }
  }
  const int next_step = state->step + state->update_stride;
  if (state->options.prefetch_forecast && next_step < state->num_control_steps) {
    const int next_k = ObservedKeyframe(*state, next_step * state->control_dt);
    const RunForecaster* forecaster = state->forecaster.get();
    const std::uint64_t seed = PredictionSeed(state->scenario.seed, index + 1);
    f.next = std::async(std::launch::async,
                        [forecaster, next_k, seed] { return forecaster->Update(next_k, seed); });
    f.next_index = index + 1;
    f.next_keyframe = next_k;
  }
  try {
    if (index == state->options.fail_prediction_at_update) {
      throw std::runtime_error("injected failure (RunOptions::fail_prediction_at_update)");
    }
    PredictionUpdate u = prefetched.valid() ? prefetched.get()
                                            : state->forecaster->Update(
                                                  k, PredictionSeed(state->scenario.seed, index));
    if (index == state->options.nan_prediction_at_update && !u.regions.empty() &&
        !u.regions[0].empty()) {
      u.regions[0][0].radius = kNaN;
    }
    if (!IsFinitePrediction(u)) throw std::runtime_error("non-finite forecast");
    f.update = std::move(u);
    f.have = true;
    f.failed = false;
    f.error.clear();
  } catch (const std::exception& e) {
    f.update = PredictionUpdate{};
    f.have = false;
    f.failed = true;
    f.error = std::string(ForecastSourceToString(state->forecaster->source())) +
              " forecaster failed at update " + std::to_string(index) + ": " + e.what();
    return;
  }
  state->prediction_metrics->Add(f.update, replay, state->step * state->control_dt);
}

void Control(RunState* state) {
  const SensedState& s = state->sensed;
  const ForecastState& f = state->forecast;
  ControllerInput& in = state->input;
  in.t = s.t;
  in.dt = state->control_dt;
  in.robot.capsules = s.robot;
  in.robot.capsule_names = state->capsule_names;
  in.robot.velocity = s.velocity;
  in.robot.nominal_velocity = s.nominal_velocity;
  in.robot.alpha = state->trajectory.path_speed();
  in.robot.max_alpha_decrease_rate = state->trajectory.CalcMaxSpeedScaleDecreaseRate();
  in.robot.human_contact = !s.contacts.empty();
  in.human = HumanOccupancy{};
  in.human.t_observed = s.t - s.observation_age;
  in.human.current = s.observed_human;
  if (f.have) {
    // The newest observation the forecast used (the current capsules are at t).
    in.human.t_observed = f.update.t_observed;
    in.human.predicted = f.update.regions;
    in.human.step_dt = f.update.occupancy_W.dt;
  } else if (f.failed) {
    in.human.forecast_failed = true;
    in.human.forecast_error = f.error;
  }
  if (state->step == state->options.nan_robot_capsule_at_step && !in.robot.capsules.empty()) {
    in.robot.capsules[0].p0.x() = kNaN;
  }
  const PlanPreview plan(state->trajectory, state->robot_model);
  in.robot.plan = &plan;
  state->out = state->controller->Update(in);
  in.robot.plan = nullptr;  // the preview ends here
}

void Act(RunState* state) {
  Trajectory& trajectory = state->trajectory;
  if (state->out.reroute) trajectory.ReplaceCurrentSegment(*state->out.reroute);
  state->alpha = trajectory.Advance(state->out.alpha, state->control_dt);
  state->scene.SetRobotCommand(trajectory.position(), trajectory.velocity());
}

void Record(RunState* state) {
  const SensedState& s = state->sensed;
  const ControllerOutput& out = state->out;
  const SsmOptions& ssm_options = state->scenario.controller.ssm;
  SafetyStep step;
  step.t = s.t;
  step.dt = state->control_dt;
  // A faulted controller step (e.g. the injected NaN input) has no usable ISO assessment; the
  // metrics take the true geometry's.
  // With sensing effects the controller assessed what it observed; the metrics take the truth.
  step.ssm = IsFiniteAssessment(out.ssm) && state->scenario.sensing.empty()
                 ? out.ssm
                 : AssessSsm(s.robot, s.velocity, s.nominal_velocity, s.human, ssm_options);
  double commanded_speed = 0.0;
  for (const CapsuleVelocity& v : s.commanded_velocity)
    commanded_speed = std::max({commanded_speed, v.v0.norm(), v.v1.norm()});
  step.robot_moving = commanded_speed > ssm_options.contact_speed_max;
  step.alpha = state->alpha;
  if (step.robot_moving) {
    step.hindsight_margin = CalcStepHindsightMargin(state);
  }
  step.contacts = s.contacts;
  step.static_collisions = CountStaticCollisions(s.robot, state->capsule_names);
  step.self_collisions = CountSelfCollisions(s.robot);
  state->safety_metrics.Add(step);

  // The log row (the controller's own assessment, as the controller saw it).
  const SsmAssessment& ssm = out.ssm;
  char row[512];
  const char* link = ssm.robot_index >= 0 ? state->capsule_names[ssm.robot_index].c_str() : "";
  const char* part =
      ssm.human_index >= 0 ? HumanPartToString(static_cast<HumanPart>(ssm.human_index)) : "";
  std::snprintf(row, sizeof(row), "%.3f,%.5f,%s,%s,%.5f,%.5f,%.4f,%.4f,%s,%d,%d,", s.t,
                ssm.min_separation, link, part, ssm.protective_separation, ssm.directed_speed,
                out.alpha_now, state->alpha, ControllerStateToString(out.state),
                s.contacts.empty() ? 0 : 1, state->trajectory.cycles_completed());
  std::string& log = state->log_csv;
  log += row;
  const ForecastState& f = state->forecast;
  if (f.have) {
    std::snprintf(row, sizeof(row), "%.3f,%.5f", s.t - f.update.t_observed,
                  CalcPredictedSeparation(s.robot, f.update.regions));
    log += row;
  } else {
    log += ",";
  }
  std::snprintf(row, sizeof(row), ",%.4f,%.4f,", out.alpha_guard, out.alpha_pred);
  log += row;
  if (std::isfinite(out.t_c)) {
    std::snprintf(row, sizeof(row), "%.4f", out.t_c);
    log += row;
  }
  log += out.fallback ? ",1" : ",0";
  log += step.robot_moving ? ",1" : ",0";
  std::snprintf(row, sizeof(row), ",%.3f\n", s.observation_age);
  log += row;
}

void RecordVideoFrame(RunState* state) {
  const Scenario& scenario = state->scenario;
  const double t = state->sensed.t;
  if (state->renderer == nullptr || state->frames_rendered >= state->num_frames ||
      t + 1e-9 < state->frames_rendered / scenario.recording.fps) {
    return;
  }
  const ControllerOutput& out = state->out;
  std::vector<OverlayLine> overlay;
  if (scenario.recording.overlay) {
    overlay = {{"t", Fixed(t, 2) + " s"},
               {"d", Fixed(out.ssm.min_separation, 3) + " m"},
               {"S_p", Fixed(out.ssm.protective_separation, 3) + " m"},
               {"alpha", Fixed(state->alpha, 2)},
               {"alpha_pred", Fixed(out.alpha_pred, 2)},
               {"controller", std::string(ControllerModeToString(scenario.controller.mode)) + " " +
                                  ControllerStateToString(out.state)}};
    if (out.fallback) overlay.push_back({"fallback", out.fallback_reason});
    const ForecastState& f = state->forecast;
    if (f.have) {
      overlay.push_back(
          {"forecast", std::string(ForecastSourceToString(state->forecaster->source())) + " " +
                           Fixed(f.update.latency_ms, 1) + " ms"});
      for (double h : PredictionMetricHorizons()) {
        const double r =
            MeanRegionRadius(f.update, static_cast<int>(std::lround(h / f.update.occupancy_W.dt)));
        overlay.push_back({"r " + Fixed(h, 1) + " s",
                           Fixed(r, 2) + " m" + (r > kMaxDrawnRegionRadius ? " (hidden)" : "")});
      }
    } else if (f.failed) {
      overlay.push_back({"forecast", "FAILED"});
    }
  }
  state->renderer->Render(state->scene.model(), state->scene.mutable_data(), overlay, &state->rgb);
  ++state->frames_rendered;
  if (state->encoder != nullptr) {
    if (state->encoder->WriteFrame(state->rgb.data(), &state->video_error)) {
      ++state->video_frames;
    } else {
      std::fprintf(stderr, "error: %s (the logs are still written)\n", state->video_error.c_str());
      state->encoder.reset();
    }
  }
}

void StepPhysics(RunState* state) {
  const mjModel* m = state->scene.model();
  mjData* d = state->scene.mutable_data();
  const double h = state->scenario.physics_timestep;
  // The person moves every substep (mocap), the robot is simulated.
  for (int k = 0; k < state->substeps; ++k) {
    state->replay.CalcPose(d->time + h, &state->scratch_pose);
    HumanReplay::ApplyToMocap(state->scene, state->scratch_pose, d);
    state->scene.ApplyGravityCompensation();
    mj_step(m, d);
  }
  ++state->steps_done;
}

RunSummary Summarize(const RunState& state) {
  RunSummary s;
  s.t_end = state.steps_done * state.control_dt;
  s.complete = state.steps_done == state.num_control_steps;
  s.controller_mode = state.scenario.controller.mode;
  s.forecaster = state.forecaster != nullptr ? state.forecaster->source() : ForecastSource::kNone;
  s.stops = state.controller->stop_events();
  s.reroute_attempts = state.controller->reroute_attempts();
  s.safety = state.safety_metrics.Summary(s.stops, s.reroute_attempts, s.t_end);
  // The task.
  s.task_cycles = state.trajectory.cycles_completed();
  s.cycle_times = state.trajectory.cycle_completion_times();
  s.cycles_nominal = state.nominal.cycles;
  s.t_task_nominal = state.nominal.t_task;
  if (s.cycles_nominal > 0) {
    if (s.task_cycles >= s.cycles_nominal) s.t_task = s.cycle_times[s.cycles_nominal - 1];
    s.success = s.t_task.has_value();
  }
  s.path_time = state.trajectory.path_time();
  s.slowdown = s.path_time > 0.0 ? s.t_end / s.path_time : kInfinity;
  // Bookkeeping.
  s.mujoco_warnings = CountDataWarnings(state.scene.data()) + MujocoWarningMessageCount();
  s.video_requested = state.want_video;
  s.video_frames = state.video_frames;
  s.video_error = state.video_error;
  if (state.prediction_metrics != nullptr) s.prediction = state.prediction_metrics->Summary();
  return s;
}

}  // namespace foresight::sim
