// The run loop (run.h).
#include "foresight/sim/run.h"

#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <sstream>

#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/ik.h"
#include "foresight/sim/mujoco_eigen.h"
#include "foresight/sim/mujoco_version.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/render.h"
#include "foresight/sim/replay.h"
#include "foresight/sim/scene.h"
#include "foresight/sim/separation.h"
#include "foresight/sim/ssm.h"
#include "foresight/sim/trajectory.h"
#include "foresight/sim/video.h"

namespace foresight::sim {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Region colours in the video, one per reported horizon (0.4, 1.0, 2.0 s): green, amber, red,
// translucent (alpha < 0.995 makes mjr_render sort them as transparent, safety.md 8.4). The
// longer horizons' regions are larger and enclose the shorter ones, so they are fainter: the
// overlapping layers of one horizon add up, and the person and the nearer regions must show.
constexpr std::array<std::array<float, 4>, 3> kRegionRgba = {
    {{0.20f, 0.85f, 0.30f, 0.12f}, {0.95f, 0.75f, 0.10f, 0.08f}, {0.90f, 0.20f, 0.20f, 0.05f}}};

// Regions wider than this are not drawn: the 1 s and 2 s regions of a walking person (about 1 m
// and 3 m, mostly the root model's acceleration term) would cover the picture, hide the robot and
// cost tens of ms per frame of translucent fill on llvmpipe. Regions of a person working in place
// stay below it at every horizon. The overlay still gives every horizon's mean region radius. [m]
constexpr double kMaxDrawnRegionRadius = 0.6;

/// The mean radius of the regions at step k (1-based) [m].
double MeanRegionRadius(const PredictionUpdate& u, int k) {
  if (k < 1 || k > static_cast<int>(u.regions.size()) || u.regions[k - 1].empty()) return 0.0;
  double sum = 0.0;
  for (const Capsule& c : u.regions[k - 1]) sum += c.radius;
  return sum / static_cast<double>(u.regions[k - 1].size());
}

/// The scenario's GP predictor, loaded before any output is written; nullptr for forecaster
/// none. A missing or unreadable model is an InputError naming the scenario file.
std::unique_ptr<HumanPredictor> MakeHumanPredictor(const Scenario& scenario,
                                                   std::filesystem::path* model_path) {
  const PredictorOptions& options = scenario.predictor;
  if (options.forecaster == ForecasterKind::kNone) return nullptr;
  *model_path = ResolveModelPath(options.model, scenario.source);
  PredictedRegionOptions regions;
  regions.kappa = options.kappa;
  regions.human_uncertainty = scenario.controller.ssm.human_uncertainty;
  regions.body = scenario.controller.body;
  try {
    return std::make_unique<HumanPredictor>(MotionPredictor(LoadPredictorModel(*model_path)),
                                            options, regions);
  } catch (const std::exception& e) {
    // InputError (a corrupt file) or a model that loads but cannot be factorised.
    throw InputError(scenario.source, 0, std::string("predictor.model: ") + e.what());
  }
}

/// The outputs that a MuJoCo error (which exits the process) still writes.
struct PartialOutputs {
  std::filesystem::path out_dir;
  const std::string* log_csv = nullptr;
  RunSummary* summary = nullptr;
};
PartialOutputs* g_partial = nullptr;

void WriteOutputs(const std::filesystem::path& out_dir, const std::string& log_csv,
                  const RunSummary& summary) {
  WriteFileAtomically(out_dir / "log.csv", log_csv);
  WriteFileAtomically(out_dir / "summary.json", summary.ToJson().dump(2) + "\n");
}

void OnMujocoFatal(const char* message) {
  if (g_partial == nullptr || g_partial->summary == nullptr) return;
  g_partial->summary->complete = false;
  g_partial->summary->error = std::string("MuJoCo error: ") + message;
  try {
    WriteOutputs(g_partial->out_dir, *g_partial->log_csv, *g_partial->summary);
  } catch (...) {
    // Exiting anyway; nothing more can be done.
  }
}

std::string Fixed(double v, int digits) {
  if (!std::isfinite(v)) return v > 0 ? "inf" : "nan";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, v);
  return buffer;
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

/// True if any active contact is between a robot geom and a human geom.
bool HasHumanContact(const Scene& scene) {
  const mjData* d = scene.data();
  const SceneIndex& index = scene.index();
  for (int c = 0; c < d->ncon; ++c) {
    const int g1 = d->contact[c].geom1, g2 = d->contact[c].geom2;
    if ((index.IsRobotGeom(g1) && index.IsHumanGeom(g2)) ||
        (index.IsRobotGeom(g2) && index.IsHumanGeom(g1))) {
      if (d->contact[c].dist <= 0) return true;
    }
  }
  return false;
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

}  // namespace

int ExpectedVideoFrames(const Scenario& scenario) {
  return static_cast<int>(std::lround(scenario.data.duration * scenario.recording.fps));
}

nlohmann::json RunSummary::ToJson() const {
  nlohmann::json j;
  j["complete"] = complete;
  if (!error.empty()) j["error"] = error;
  j["t_end"] = t_end;
  auto finite_or_null = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
  };
  j["d_min"] = finite_or_null(d_min);
  j["t_dmin"] = t_dmin;
  nlohmann::json by_part = nlohmann::json::object();
  for (size_t i = 0; i < d_min_by_part.size(); ++i) {
    by_part[HumanPartToString(static_cast<HumanPart>(i))] = finite_or_null(d_min_by_part[i]);
  }
  j["d_min_by_part"] = by_part;
  j["t_violation"] = t_violation;
  j["n_violation"] = n_violation;
  j["max_violation_depth"] = finite_or_null(max_violation_depth);
  j["violation_integral"] = violation_integral;
  j["n_pstop"] = n_pstop;
  j["pstop_time_total"] = pstop_time_total;
  j["pstop_time_max"] = pstop_time_max;
  j["alpha_mean"] = alpha_mean;
  j["time_scaled_fraction"] = time_scaled_fraction;
  j["n_contact"] = n_contact;
  j["n_contact_critical"] = n_contact_critical;
  j["task_cycles"] = task_cycles;
  j["cycle_times"] = cycle_times;
  j["run_wall_time"] = run_wall_time;
  j["rtf"] = rtf;
  j["mujoco_warnings"] = mujoco_warnings;
  j["mujoco_version"] = MujocoVersion();
  j["video"] = {{"requested", video_requested},
                {"written", video_written},
                {"frames", video_frames},
                {"error", video_error}};
  j["prediction"] = prediction.ToJson();
  return j;
}

RunSummary RunScenario(const Scenario& scenario, const RunOptions& options) {
  const auto wall_start = Clock::now();
  InstallMujocoHandlers();
  ResetMujocoWarningMessages();
  SetMujocoContext(scenario.source.string() + " (setup)");

  // ---- Set-up: everything that can fail on bad input fails here, before any output. ----
  const Motion motion = ReadMotion(options.data_root, scenario.data.sequence);
  ReplayOptions replay_options;
  replay_options.position = scenario.person.position;
  replay_options.yaw = scenario.person.yaw;
  replay_options.apply_root_motion = scenario.person.apply_root_motion;
  const HumanReplay replay(motion, scenario.data.start_frame, scenario.data.duration,
                           replay_options);

  SceneOptions scene_options;
  scene_options.timestep = scenario.physics_timestep;
  scene_options.p_WR = scenario.robot.base_position;
  scene_options.offscreen_width = std::max(scenario.recording.width, 16);
  scene_options.offscreen_height = std::max(scenario.recording.height, 16);
  Scene scene(scene_options);
  const mjModel* m = scene.model();
  mjData* d = scene.mutable_data();
  const bool want_video = scenario.recording.video && !options.no_video;
  if (want_video && mj_name2id(m, mjOBJ_CAMERA, scenario.recording.camera.c_str()) < 0) {
    throw InputError(scenario.source, 0,
                     "recording.camera '" + scenario.recording.camera +
                         "' is not a camera of the work cell (overview, side, top)");
  }
  const std::vector<Eigen::VectorXd> q_waypoints = SolveWaypoints(scenario, scene);
  TrajectoryOptions trajectory_options =
      TrajectoryOptions::ForPanda(scenario.robot.joint_speed_fraction);
  trajectory_options.profile = scenario.robot.profile;
  trajectory_options.dwell_time = scenario.robot.dwell_time;
  trajectory_options.cyclic = true;
  trajectory_options.max_alpha_increase_rate = scenario.controller.ssm.alpha_increase_rate;
  Trajectory trajectory(Panda().q_ready, q_waypoints, trajectory_options);
  std::unique_ptr<SafetyController> controller = MakeSafetyController(scenario.controller);
  std::filesystem::path model_path;
  const std::unique_ptr<HumanPredictor> predictor = MakeHumanPredictor(scenario, &model_path);

  const int substeps = std::max(
      1, static_cast<int>(std::lround(scenario.control_period / scenario.physics_timestep)));
  const double control_dt = substeps * scenario.physics_timestep;
  const int num_control_steps = static_cast<int>(std::lround(scenario.data.duration / control_dt));
  const int num_frames = want_video ? ExpectedVideoFrames(scenario) : 0;
  // The scenario reader makes update_period a whole number of control periods.
  const int update_stride =
      std::max(1, static_cast<int>(std::lround(scenario.predictor.update_period / control_dt)));

  std::filesystem::create_directories(options.out_dir);
  WriteFileAtomically(options.out_dir / "scenario.yaml", WriteScenarioYaml(scenario));

  RunSummary summary;
  summary.video_requested = want_video;
  summary.d_min = kInf;
  summary.d_min_by_part.assign(kNumHumanParts, kInf);
  summary.max_violation_depth = -kInf;
  std::string log_csv =
      "t,d,closest_robot_link,closest_human_part,S_p,v_dir,alpha_now,alpha,state,contact,"
      "cycles,pred_age,pred_d_min\n";
  PartialOutputs partial{options.out_dir, &log_csv, &summary};
  g_partial = &partial;
  SetMujocoFatalHook(OnMujocoFatal);
  struct HookReset {
    ~HookReset() {
      g_partial = nullptr;
      SetMujocoFatalHook(nullptr);
    }
  } hook_reset;

  std::unique_ptr<OffscreenRenderer> renderer;
  std::unique_ptr<VideoEncoder> encoder;
  if (want_video) {
    RenderOptions render_options;
    render_options.width = scenario.recording.width;
    render_options.height = scenario.recording.height;
    render_options.camera = scenario.recording.camera;
    renderer = std::make_unique<OffscreenRenderer>(m, render_options);
    VideoOptions video_options;
    video_options.width = scenario.recording.width;
    video_options.height = scenario.recording.height;
    video_options.fps = scenario.recording.fps;
    video_options.ffmpeg = options.ffmpeg;
    encoder =
        VideoEncoder::Start(options.out_dir / "video.mp4", video_options, &summary.video_error);
    if (encoder == nullptr) {
      std::fprintf(stderr, "error: video disabled: %s (the logs are still written)\n",
                   summary.video_error.c_str());
    }
  }

  // ---- The loop. ----
  // The prediction in use (the newest), and the run's prediction metrics.
  PredictionUpdate prediction;
  bool have_prediction = false;
  int num_updates = 0;
  std::unique_ptr<PredictionMetrics> prediction_metrics;
  if (predictor != nullptr) {
    prediction_metrics = std::make_unique<PredictionMetrics>(
        scenario.predictor, model_path.string(), scenario.data.duration);
  }
  auto prediction_summary = [&] {
    return prediction_metrics != nullptr ? prediction_metrics->Summary() : PredictionSummary{};
  };
  if (renderer != nullptr && predictor != nullptr && scenario.recording.regions) {
    renderer->set_decorator([&](mjvScene* scn) {
      if (!have_prediction) return;
      const auto horizons = PredictionMetricHorizons();
      std::vector<Capsule> drawn;
      for (size_t h = 0; h < horizons.size() && h < kRegionRgba.size(); ++h) {
        const int k = static_cast<int>(std::lround(horizons[h] / prediction.occupancy_W.dt));
        if (k < 1 || k > static_cast<int>(prediction.regions.size())) continue;
        drawn.clear();
        for (const Capsule& c : prediction.regions[k - 1]) {
          if (c.radius <= kMaxDrawnRegionRadius) drawn.push_back(c);
        }
        AddCapsuleGeoms(scn, RemoveContainedCapsules(drawn), kRegionRgba[h]);
      }
    });
  }
  HumanPose pose;
  std::vector<Capsule> robot_capsules, human_capsules;
  std::vector<CapsuleVelocity> velocity, nominal_velocity;
  std::vector<double> jac;
  std::vector<std::string> capsule_names;
  for (const auto& c : PandaCapsules()) capsule_names.push_back(c.name);
  std::vector<unsigned char> rgb;
  bool in_violation = false, in_contact = false;
  double alpha_sum = 0.0;
  int scaled_steps = 0, steps_done = 0, frames_rendered = 0;
  auto last_progress = Clock::now();
  replay.CalcPose(0.0, &pose);
  HumanReplay::ApplyToMocap(scene, pose, d);
  mj_forward(m, d);

  try {
    for (int step = 0; step < num_control_steps; ++step) {
      if (options.stop_requested != nullptr && options.stop_requested->load()) {
        summary.error = "interrupted";
        break;
      }
      const double t = step * control_dt;
      char context[64];
      std::snprintf(context, sizeof(context), " t=%.3f s", t);
      SetMujocoContext(scenario.source.string() + context);

      // Observe: human capsules at t, robot capsules and velocities of the current state.
      replay.CalcPose(t, &pose);
      human_capsules = CalcHumanCapsules(pose.p_WJ, scenario.controller.body);
      CalcRobotCapsules(scene, &robot_capsules);
      CalcRobotCapsuleVelocities(scene, robot_capsules, scene.robot_dq(), &jac, &velocity);
      const PandaVector path_velocity = trajectory.CalcPathVelocity(trajectory.path_time());
      CalcRobotCapsuleVelocities(scene, robot_capsules, path_velocity, &jac, &nominal_velocity);
      const bool contact = HasHumanContact(scene);

      // Predict from the newest keyframe every update_period.
      if (predictor != nullptr && step % update_stride == 0) {
        const int k = std::min(replay.num_keyframes() - 1,
                               static_cast<int>(std::floor(t / HumanReplay::kKeyframeDt + 1e-9)));
        prediction = predictor->Update(motion, scenario.data.start_frame, replay, k,
                                       PredictionSeed(scenario.seed, num_updates));
        prediction_metrics->Add(prediction, replay);
        ++num_updates;
        have_prediction = true;
      }

      ControllerInput input;
      input.t = t;
      input.dt = control_dt;
      input.robot.capsules = robot_capsules;
      input.robot.capsule_names = capsule_names;
      input.robot.velocity = velocity;
      input.robot.nominal_velocity = nominal_velocity;
      input.robot.alpha = trajectory.path_speed();
      input.robot.max_alpha_decrease_rate = trajectory.CalcMaxSpeedScaleDecreaseRate();
      input.robot.human_contact = contact;
      input.human.t_observed = t;
      input.human.current = human_capsules;
      if (have_prediction) {
        // The newest observation the prediction used (the current capsules are at t).
        input.human.t_observed = prediction.t_observed;
        input.human.predicted = prediction.regions;
        input.human.step_dt = prediction.occupancy_W.dt;
      }
      const ControllerOutput out = controller->Update(input);

      // Metrics.
      const SsmAssessment& ssm = out.ssm;
      if (ssm.min_separation < summary.d_min) {
        summary.d_min = ssm.min_separation;
        summary.t_dmin = t;
      }
      for (int p = 0;
           p < kNumHumanParts && p < static_cast<int>(ssm.min_separation_by_human.size()); ++p) {
        summary.d_min_by_part[p] =
            std::min(summary.d_min_by_part[p], ssm.min_separation_by_human[p]);
      }
      if (ssm.violation) {
        summary.t_violation += control_dt;
        if (!in_violation) ++summary.n_violation;
      }
      in_violation = ssm.violation;
      summary.max_violation_depth = std::max(summary.max_violation_depth, ssm.max_violation_depth);
      summary.violation_integral += std::max(0.0, ssm.max_violation_depth) * control_dt;
      if (contact && !in_contact) {
        ++summary.n_contact;
        if (ssm.max_robot_speed > scenario.controller.ssm.contact_speed_max) {
          ++summary.n_contact_critical;
        }
      }
      in_contact = contact;

      // Act: advance the path by alpha and command the servos.
      const double alpha = trajectory.Advance(out.alpha, control_dt);
      alpha_sum += alpha;
      if (alpha < 1.0) ++scaled_steps;
      const Eigen::VectorXd q_cmd = trajectory.position();
      const Eigen::VectorXd dq_cmd = trajectory.velocity();
      scene.SetRobotCommand(q_cmd, dq_cmd);

      // Log row.
      {
        char row[512];
        const char* link = ssm.robot_index >= 0 ? capsule_names[ssm.robot_index].c_str() : "";
        const char* part =
            ssm.human_index >= 0 ? HumanPartToString(static_cast<HumanPart>(ssm.human_index)) : "";
        std::snprintf(row, sizeof(row), "%.3f,%.5f,%s,%s,%.5f,%.5f,%.4f,%.4f,%s,%d,%d,", t,
                      ssm.min_separation, link, part, ssm.protective_separation, ssm.directed_speed,
                      out.alpha_now, alpha, ControllerStateToString(out.state), contact ? 1 : 0,
                      trajectory.cycles_completed());
        log_csv += row;
        if (have_prediction) {
          std::snprintf(row, sizeof(row), "%.3f,%.5f", t - prediction.t_observed,
                        CalcPredictedSeparation(robot_capsules, prediction.regions));
          log_csv += row;
        } else {
          log_csv += ",";
        }
        log_csv += "\n";
      }

      // Video frame k at t = k / fps (the first control step at or after it).
      if (renderer != nullptr && frames_rendered < num_frames &&
          t + 1e-9 >= frames_rendered / scenario.recording.fps) {
        std::vector<OverlayLine> overlay;
        if (scenario.recording.overlay) {
          overlay = {
              {"t", Fixed(t, 2) + " s"},
              {"d", Fixed(ssm.min_separation, 3) + " m"},
              {"S_p", Fixed(ssm.protective_separation, 3) + " m"},
              {"alpha", Fixed(alpha, 2)},
              {ControllerModeToString(controller->mode()), ControllerStateToString(out.state)}};
          if (have_prediction) {
            overlay.push_back({"pred", Fixed(prediction.latency_ms, 1) + " ms"});
            for (double h : PredictionMetricHorizons()) {
              const double r = MeanRegionRadius(
                  prediction, static_cast<int>(std::lround(h / prediction.occupancy_W.dt)));
              overlay.push_back(
                  {"r " + Fixed(h, 1) + " s",
                   Fixed(r, 2) + " m" + (r > kMaxDrawnRegionRadius ? " (hidden)" : "")});
            }
          }
        }
        renderer->Render(m, d, overlay, &rgb);
        ++frames_rendered;
        if (encoder != nullptr) {
          if (encoder->WriteFrame(rgb.data(), &summary.video_error)) {
            ++summary.video_frames;
          } else {
            std::fprintf(stderr, "error: %s (the logs are still written)\n",
                         summary.video_error.c_str());
            encoder.reset();
          }
        }
      }

      // Physics: the person moves every substep (mocap), the robot is simulated.
      for (int k = 0; k < substeps; ++k) {
        replay.CalcPose(d->time + scenario.physics_timestep, &pose);
        HumanReplay::ApplyToMocap(scene, pose, d);
        scene.ApplyGravityCompensation();
        mj_step(m, d);
      }
      ++steps_done;
      summary.t_end = (step + 1) * control_dt;

      if (options.progress && Clock::now() - last_progress > std::chrono::seconds(1)) {
        last_progress = Clock::now();
        const double wall = std::chrono::duration<double>(last_progress - wall_start).count();
        char pred[64] = "";
        if (have_prediction) {
          std::snprintf(pred, sizeof(pred), ", predictor %.0f ms", prediction.latency_ms);
        }
        std::fprintf(
            stderr, "\r[run %s] t = %.1f / %.1f s, d_min = %.3f m, cycles = %d%s, %.1fx real time ",
            scenario.name.c_str(), summary.t_end, scenario.data.duration, summary.d_min,
            trajectory.cycles_completed(), pred, summary.t_end / std::max(wall, 1e-9));
        std::fflush(stderr);
      }
    }
  } catch (const std::exception& e) {
    summary.complete = false;
    summary.error = e.what();
    summary.prediction = prediction_summary();
    WriteOutputs(options.out_dir, log_csv, summary);
    throw;
  }
  if (options.progress) std::fprintf(stderr, "\n");

  // ---- Summary. ----
  summary.complete = summary.error.empty() && steps_done == num_control_steps;
  summary.alpha_mean = steps_done > 0 ? alpha_sum / steps_done : 1.0;
  summary.time_scaled_fraction = steps_done > 0 ? double(scaled_steps) / steps_done : 0.0;
  for (const StopEvent& stop : controller->stop_events()) {
    const double duration = stop.Duration(summary.t_end);
    ++summary.n_pstop;
    summary.pstop_time_total += duration;
    summary.pstop_time_max = std::max(summary.pstop_time_max, duration);
  }
  summary.task_cycles = trajectory.cycles_completed();
  summary.cycle_times = trajectory.cycle_completion_times();
  summary.mujoco_warnings = CountDataWarnings(d) + MujocoWarningMessageCount();
  summary.prediction = prediction_summary();
  if (encoder != nullptr) {
    // An interrupted run keeps the video of what it simulated.
    if (encoder->Finish(&summary.video_error)) {
      summary.video_written = true;
    } else {
      std::fprintf(stderr, "error: %s (the logs are still written)\n", summary.video_error.c_str());
    }
  }
  summary.run_wall_time = std::chrono::duration<double>(Clock::now() - wall_start).count();
  summary.rtf = summary.t_end / std::max(summary.run_wall_time, 1e-9);
  WriteOutputs(options.out_dir, log_csv, summary);
  return summary;
}

}  // namespace foresight::sim
