// The work cell as one MuJoCo model: floor, table, the Panda on a pedestal on the table, the
// replayed person (mocap bones), lights and named cameras. Scene owns mjModel/mjData.
//
// World frame W (MuJoCo's, z up, metres): origin on the floor under the table centre.
//  - table top: z = kTableHeight, x in [-0.6, 0.6], y in [-0.45, 0.45]
//  - robot base R: on a base plate on the table top, by default at p_WR = (0, 0, 0.75) (the
//    scenario's robot.base_position), x_R = x_W; it reaches about 0.855 m around R
//  - person: placed by the scenario (replay.h), feet on the floor; e.g. standing at (0.9, 0) with
//    yaw = pi faces the robot across the table.
// Collision bits: world geoms contype 1 / conaffinity 0, robot 2 / 4, human 4 / 2, so the robot
// and the human touch each other and nothing else (the human is mocap and is never pushed).
// Cameras: "overview", "side", "top".
#pragma once

#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "foresight/sim/panda.h"

namespace foresight::sim {

inline constexpr double kTableHeight = 0.75;                             ///< table top [m]
inline const Eigen::Vector3d kDefaultRobotBase{0.0, 0.0, kTableHeight};  ///< p_WR [m]

struct SceneOptions {
  double timestep = 0.002;                   ///< physics step [s]
  Eigen::Vector3d p_WR = kDefaultRobotBase;  ///< robot base position [m]
  double yaw_WR = 0.0;                       ///< robot base yaw about z_W [rad]
  int offscreen_width = 640;                 ///< <visual><global offwidth> [px]
  int offscreen_height = 480;                ///< <visual><global offheight> [px]
  int shadow_size = 1024;                    ///< <quality shadowsize> (safety.md 8.5)
  int offscreen_samples = 4;                 ///< <quality offsamples> (multisampling)
  PandaMjcfOptions panda;                    ///< robot gains
  /// False with *error naming the first bad field and its value.
  bool IsValid(std::string* error) const;
};

/// The complete work-cell MJCF text (robot and human generated from their tables).
std::string MakeWorkCellMjcf(const SceneOptions& options);

/// The MJCF files kept in models/ (generated, never edited by hand): "workcell.xml" (the default
/// work cell), "panda.xml" and "humanoid.xml" (each alone on a floor). Returns (file name, text).
/// A test checks that models/ holds exactly this text; FORESIGHT_UPDATE_MODELS=1 rewrites it.
std::vector<std::pair<std::string, std::string>> MakeModelFiles();

/// Ids into the compiled model, looked up once by name.
struct SceneIndex {
  std::array<int, kPandaNumJoints> robot_joint{};              ///< joint ids of panda_joint1..7
  std::array<int, kPandaNumJoints> robot_qpos{};               ///< their qpos addresses
  std::array<int, kPandaNumJoints> robot_dof{};                ///< their dof addresses
  std::array<int, kPandaNumJoints> robot_position_actuator{};  ///< panda_pos1..7
  std::array<int, kPandaNumJoints> robot_velocity_actuator{};  ///< panda_vel1..7
  std::array<int, kPandaNumLinkFrames> robot_link_body{};      ///< link0..7, hand
  int robot_tcp_site = -1;                                     ///< panda_tcp
  std::vector<int> robot_geom;        ///< (n) capsule geoms, in PandaCapsules() order
  std::vector<int> human_bone_body;   ///< (HumanBones().size()) body ids, in HumanBones() order
  std::vector<int> human_bone_mocap;  ///< their mocap ids
  std::vector<int> human_geom;        ///< their geom ids
  bool IsRobotGeom(int geom) const;
  bool IsHumanGeom(int geom) const;
  /// Index into HumanBones() of a human geom, or -1.
  int HumanBoneOfGeom(int geom) const;
  /// Index into PandaCapsules() of a robot geom, or -1.
  int RobotCapsuleOfGeom(int geom) const;
};

struct MjModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct MjDataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

/// Compiles MJCF text (through an in-memory VFS). @throws InputError naming path_for_errors and
/// MuJoCo's message if it does not compile.
MjModelPtr CompileMjcf(const std::string& xml, const std::filesystem::path& path_for_errors);

/// The work cell: model, data and the index. Move-only.
class Scene {
 public:
  Scene(const Scene&) = delete;
  Scene& operator=(const Scene&) = delete;
  Scene(Scene&&) = default;
  Scene& operator=(Scene&&) = default;

  /// Generates and compiles the work cell; the robot starts at Panda().q_ready, at rest, with
  /// its servos holding that pose. @throws std::invalid_argument if !options.IsValid().
  explicit Scene(const SceneOptions& options = {});

  const mjModel* model() const { return model_.get(); }
  mjModel* mutable_model() { return model_.get(); }
  const mjData* data() const { return data_.get(); }
  mjData* mutable_data() { return data_.get(); }
  const SceneIndex& index() const { return index_; }
  const SceneOptions& options() const { return options_; }
  const std::string& xml() const { return xml_; }

  /// Robot joint angles q [rad] from data().
  PandaVector robot_q() const;
  PandaVector robot_dq() const;
  /// Sets qpos (and zero qvel) and the servo commands to q; call mj_forward after.
  void SetRobotState(const PandaVector& q);
  /// Commands the servos: position q_cmd [rad] and velocity feed-forward dq_cmd [rad/s].
  void SetRobotCommand(const PandaVector& q_cmd, const PandaVector& dq_cmd);
  /// Sets qfrc_applied on the robot dofs to the bias forces (gravity, Coriolis) of the current
  /// state, so the servos only correct errors. Uses d->qfrc_bias from the last forward pass.
  void ApplyGravityCompensation();

  /// A fresh mjData for the same model (scratch for IK and planning).
  MjDataPtr MakeScratchData() const;

 private:
  SceneOptions options_;
  std::string xml_;
  MjModelPtr model_;
  MjDataPtr data_;
  SceneIndex index_;
};

// ---- MuJoCo error and warning handlers (style.md 2.7) ----------------------------------------

/// Installs mju_user_error / mju_user_warning (idempotent). Warnings are counted and logged to
/// stderr with the current context; an error logs with context, calls the fatal hook (if any, so a
/// run can still write its summary) and exits with status 1 (nothing throws through C frames).
void InstallMujocoHandlers();
/// Text prefixed to every MuJoCo message, e.g. "scenarios/smoke.yaml t=1.234 s".
void SetMujocoContext(const std::string& context);
/// Called once on a MuJoCo error before the process exits (e.g. to write summary.json).
void SetMujocoFatalHook(void (*hook)(const char* message));
/// Number of MuJoCo warning messages since the last reset, and the last one.
int MujocoWarningMessageCount();
std::string LastMujocoWarningMessage();
void ResetMujocoWarningMessages();
/// Sum of d->warning[i].number over all warning kinds.
int CountDataWarnings(const mjData* d);

}  // namespace foresight::sim
