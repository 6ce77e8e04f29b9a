// Work-cell assembly, compilation through an in-memory VFS, name lookup, and the MuJoCo
// error/warning handlers.
#include "foresight/sim/scene.h"

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <mutex>
#include <sstream>

#include "foresight/predictor/error.h"
#include "foresight/predictor/skeleton.h"
#include "foresight/sim/humanoid.h"
#include "mjcf_util.h"

namespace foresight::sim {
namespace {

using Eigen::Vector3d;
using internal::Num;
using internal::Vec;

/// A fixed camera at pos looking at target with world z up: MJCF xyaxes (the camera looks
/// along its -z).
std::string CameraXml(const std::string& name, const Vector3d& pos, const Vector3d& target,
                      double fovy_deg) {
  const Vector3d forward = (target - pos).normalized();
  const Vector3d x = forward.cross(Vector3d::UnitZ()).normalized();
  const Vector3d y = x.cross(forward);
  return "<camera name=\"" + name + "\" pos=\"" + Vec(pos) + "\" xyaxes=\"" + Vec(x) + " " +
         Vec(y) + "\" fovy=\"" + Num(fovy_deg) + "\"/>\n";
}

int MustFind(const mjModel* m, mjtObj type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  FORESIGHT_THROW_UNLESS(id >= 0, "work-cell model has no object named " + name);
  return id;
}

// Handler state. MuJoCo calls the handlers from whatever thread runs it; a mutex keeps the text
// consistent.
std::mutex g_handler_mutex;
std::string g_context;
std::string g_last_warning;
std::atomic<int> g_warning_count{0};
void (*g_fatal_hook)(const char*) = nullptr;

void OnMujocoWarning(const char* message) {
  std::lock_guard<std::mutex> lock(g_handler_mutex);
  ++g_warning_count;
  g_last_warning = message;
  std::fprintf(stderr, "MuJoCo warning [%s]: %s\n", g_context.c_str(), message);
}

void OnMujocoError(const char* message) {
  {
    std::lock_guard<std::mutex> lock(g_handler_mutex);
    std::fprintf(stderr, "MuJoCo error [%s]: %s\n", g_context.c_str(), message);
  }
  if (g_fatal_hook != nullptr) g_fatal_hook(message);
  std::exit(1);
}

}  // namespace

bool SceneOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "SceneOptions::" + message;
    return false;
  };
  if (!(timestep > 0 && timestep <= 0.01)) {
    return fail("timestep = " + Num(timestep) + "; must be in (0, 0.01] s");
  }
  if (!p_WR.allFinite()) return fail("p_WR is not finite");
  if (offscreen_width < 16 || offscreen_height < 16 || offscreen_width > 4096 ||
      offscreen_height > 4096) {
    return fail("offscreen size = " + std::to_string(offscreen_width) + "x" +
                std::to_string(offscreen_height) + "; must be in [16, 4096]");
  }
  if (shadow_size < 64) return fail("shadow_size = " + std::to_string(shadow_size) + "; >= 64");
  if (offscreen_samples < 0) return fail("offscreen_samples < 0");
  return panda.IsValid(error);
}

std::string MakeWorkCellMjcf(const SceneOptions& options) {
  std::ostringstream x;
  const double top = kTableHeight;
  x << "<mujoco model=\"foresight_workcell\">\n"
    << "<compiler autolimits=\"true\" angle=\"radian\"/>\n"
    << "<option timestep=\"" << Num(options.timestep)
    << "\" integrator=\"implicit\" gravity=\"0 0 -9.81\"/>\n"
    << "<size nconmax=\"200\" njmax=\"500\"/>\n"
    << "<visual>\n"
    << "  <global offwidth=\"" << options.offscreen_width << "\" offheight=\""
    << options.offscreen_height << "\"/>\n"
    << "  <quality shadowsize=\"" << options.shadow_size << "\" offsamples=\""
    << options.offscreen_samples << "\"/>\n"
    << "  <headlight ambient=\"0.35 0.35 0.35\" diffuse=\"0.4 0.4 0.4\" specular=\"0.1 0.1 "
       "0.1\"/>\n"
    << "</visual>\n"
    << "<asset>\n"
    << "  <texture name=\"grid\" type=\"2d\" builtin=\"checker\" width=\"256\" height=\"256\" "
       "rgb1=\"0.55 0.57 0.6\" rgb2=\"0.45 0.47 0.5\"/>\n"
    << "  <texture name=\"sky\" type=\"skybox\" builtin=\"gradient\" rgb1=\"0.55 0.65 0.75\" "
       "rgb2=\"0.15 0.15 0.18\" width=\"64\" height=\"64\"/>\n"
    << "  <material name=\"floor\" texture=\"grid\" texrepeat=\"8 8\" reflectance=\"0\"/>\n"
    << "  <material name=\"table\" rgba=\"0.62 0.48 0.33 1\"/>\n"
    << "  <material name=\"metal\" rgba=\"0.3 0.3 0.33 1\"/>\n"
    << "</asset>\n"
    << "<worldbody>\n"
    << "<light name=\"key\" directional=\"true\" pos=\"1 -1 4\" dir=\"-0.3 0.3 -1\" "
       "diffuse=\"0.6 0.6 0.6\" castshadow=\"true\"/>\n"
    << "<light name=\"fill\" directional=\"true\" pos=\"-2 2 3\" dir=\"0.5 -0.5 -1\" "
       "diffuse=\"0.25 0.25 0.25\" castshadow=\"false\"/>\n"
    << "<geom name=\"floor\" type=\"plane\" size=\"5 5 0.1\" material=\"floor\" contype=\"1\" "
       "conaffinity=\"0\"/>\n"
    << "<body name=\"table\" pos=\"0 0 0\">\n"
    << "  <geom name=\"table_top\" type=\"box\" pos=\"0 0 " << Num(top - 0.025)
    << "\" size=\"0.6 0.45 0.025\" material=\"table\" contype=\"1\" conaffinity=\"0\"/>\n";
  for (int i = 0; i < 4; ++i) {
    const double sx = (i & 1) ? 1 : -1, sy = (i & 2) ? 1 : -1;
    x << "  <geom name=\"table_leg" << i << "\" type=\"box\" pos=\"" << Num(0.55 * sx) << " "
      << Num(0.4 * sy) << " " << Num((top - 0.05) / 2) << "\" size=\"0.03 0.03 "
      << Num((top - 0.05) / 2) << "\" material=\"table\" contype=\"1\" conaffinity=\"0\"/>\n";
  }
  x << "</body>\n";
  // Base plate (or pedestal) under the robot, from the table top up to p_WR; at least 1 cm.
  const double pedestal = std::max(options.p_WR.z() - top, 0.01);
  x << "<geom name=\"robot_pedestal\" type=\"cylinder\" pos=\"" << Num(options.p_WR.x()) << " "
    << Num(options.p_WR.y()) << " " << Num(top + pedestal / 2) << "\" size=\"0.11 "
    << Num(pedestal / 2) << "\" material=\"metal\" contype=\"1\" conaffinity=\"0\"/>\n";
  // overview: from the front-left corner, framing the table and 2.5 m of floor beyond it (+x),
  // where scenarios place the person; side: along -y; top: straight down.
  x << CameraXml("overview", Vector3d(1.6, -3.0, 2.3), Vector3d(0.7, 0, 0.8), 55)
    << CameraXml("side", Vector3d(0.8, -3.6, 1.3), Vector3d(0.8, 0, 1.0), 50)
    << CameraXml("top", Vector3d(0.8, -0.01, 5.0), Vector3d(0.8, 0, 0), 50);
  x << MakePandaBodyMjcf(options.p_WR, options.yaw_WR, options.panda);
  x << MakeHumanoidMjcf(H36mSkeleton());
  x << "</worldbody>\n<actuator>\n"
    << MakePandaActuatorMjcf(options.panda) << "</actuator>\n"
    << "</mujoco>\n";
  return x.str();
}

std::vector<std::pair<std::string, std::string>> MakeModelFiles() {
  const SceneOptions options;
  const std::string header =
      "<!-- Generated by foresight (src/sim/scene.cc MakeModelFiles) from the tables of\n"
      "     safety.md 1.2 and 9.1 and the H3.6M skeleton; do not edit by hand. -->\n";
  const std::string floor =
      "<light directional=\"true\" pos=\"0 0 3\" dir=\"0 0 -1\"/>\n"
      "<geom name=\"floor\" type=\"plane\" size=\"3 3 0.1\" rgba=\"0.5 0.5 0.5 1\"/>\n";
  std::string panda =
      header + "<mujoco model=\"panda\">\n" + "<compiler autolimits=\"true\" angle=\"radian\"/>\n" +
      "<option integrator=\"implicit\"/>\n<worldbody>\n" + floor +
      MakePandaBodyMjcf(Vector3d::Zero(), 0.0, options.panda) + "</worldbody>\n<actuator>\n" +
      MakePandaActuatorMjcf(options.panda) + "</actuator>\n</mujoco>\n";
  std::string humanoid = header + "<mujoco model=\"h36m_humanoid\">\n" +
                         "<compiler autolimits=\"true\" angle=\"radian\"/>\n<worldbody>\n" + floor +
                         MakeHumanoidMjcf(H36mSkeleton()) + "</worldbody>\n</mujoco>\n";
  return {{"workcell.xml", header + MakeWorkCellMjcf(options)},
          {"panda.xml", panda},
          {"humanoid.xml", humanoid}};
}

MjModelPtr CompileMjcf(const std::string& xml, const std::filesystem::path& path_for_errors) {
  InstallMujocoHandlers();
  // mjVFS is about 2 MB of fixed arrays: keep it off the stack.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* kName = "foresight_model.xml";
  FORESIGHT_DEMAND(mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(xml.size())) == 0);
  const int index = mj_findFileVFS(vfs.get(), kName);
  FORESIGHT_DEMAND(index >= 0);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char error[1024] = "";
  mjModel* m = mj_loadXML(kName, vfs.get(), error, sizeof(error));
  mj_deleteVFS(vfs.get());
  if (m == nullptr) throw InputError(path_for_errors, 0, std::string("MuJoCo: ") + error);
  return MjModelPtr(m);
}

bool SceneIndex::IsRobotGeom(int geom) const { return RobotCapsuleOfGeom(geom) >= 0; }
bool SceneIndex::IsHumanGeom(int geom) const { return HumanBoneOfGeom(geom) >= 0; }

int SceneIndex::HumanBoneOfGeom(int geom) const {
  for (size_t i = 0; i < human_geom.size(); ++i) {
    if (human_geom[i] == geom) return static_cast<int>(i);
  }
  return -1;
}

int SceneIndex::RobotCapsuleOfGeom(int geom) const {
  for (size_t i = 0; i < robot_geom.size(); ++i) {
    if (robot_geom[i] == geom) return static_cast<int>(i);
  }
  return -1;
}

Scene::Scene(const SceneOptions& options) : options_(options) {
  std::string error;
  FORESIGHT_THROW_UNLESS(options.IsValid(&error), error);
  xml_ = MakeWorkCellMjcf(options);
  model_ = CompileMjcf(xml_, "<generated work cell>");
  data_.reset(mj_makeData(model_.get()));
  FORESIGHT_DEMAND(data_ != nullptr);
  const mjModel* m = model_.get();
  for (int i = 0; i < kPandaNumJoints; ++i) {
    const std::string n = std::to_string(i + 1);
    const int j = MustFind(m, mjOBJ_JOINT, "panda_joint" + n);
    index_.robot_joint[i] = j;
    index_.robot_qpos[i] = m->jnt_qposadr[j];
    index_.robot_dof[i] = m->jnt_dofadr[j];
    index_.robot_position_actuator[i] = MustFind(m, mjOBJ_ACTUATOR, "panda_pos" + n);
    index_.robot_velocity_actuator[i] = MustFind(m, mjOBJ_ACTUATOR, "panda_vel" + n);
  }
  for (int l = 0; l < kPandaNumLinkFrames; ++l) {
    index_.robot_link_body[l] = MustFind(m, mjOBJ_BODY, "panda_" + PandaLinkName(l));
  }
  index_.robot_tcp_site = MustFind(m, mjOBJ_SITE, "panda_tcp");
  for (const RobotCapsule& c : PandaCapsules()) {
    index_.robot_geom.push_back(MustFind(m, mjOBJ_GEOM, "panda_" + c.name));
  }
  for (const HumanBone& bone : HumanBones()) {
    const int b = MustFind(m, mjOBJ_BODY, "human_" + bone.name);
    index_.human_bone_body.push_back(b);
    index_.human_bone_mocap.push_back(m->body_mocapid[b]);
    FORESIGHT_DEMAND(m->body_mocapid[b] >= 0);
    index_.human_geom.push_back(MustFind(m, mjOBJ_GEOM, "human_" + bone.name + "_geom"));
  }
  SetRobotState(Panda().q_ready);
  mj_forward(model_.get(), data_.get());
}

PandaVector Scene::robot_q() const {
  PandaVector q;
  for (int i = 0; i < kPandaNumJoints; ++i) q[i] = data_->qpos[index_.robot_qpos[i]];
  return q;
}

PandaVector Scene::robot_dq() const {
  PandaVector dq;
  for (int i = 0; i < kPandaNumJoints; ++i) dq[i] = data_->qvel[index_.robot_dof[i]];
  return dq;
}

void Scene::SetRobotState(const PandaVector& q) {
  for (int i = 0; i < kPandaNumJoints; ++i) {
    data_->qpos[index_.robot_qpos[i]] = q[i];
    data_->qvel[index_.robot_dof[i]] = 0.0;
  }
  SetRobotCommand(q, PandaVector::Zero());
}

void Scene::SetRobotCommand(const PandaVector& q_cmd, const PandaVector& dq_cmd) {
  for (int i = 0; i < kPandaNumJoints; ++i) {
    data_->ctrl[index_.robot_position_actuator[i]] = q_cmd[i];
    data_->ctrl[index_.robot_velocity_actuator[i]] = dq_cmd[i];
  }
}

void Scene::ApplyGravityCompensation() {
  for (int i = 0; i < kPandaNumJoints; ++i) {
    const int v = index_.robot_dof[i];
    data_->qfrc_applied[v] = data_->qfrc_bias[v];
  }
}

MjDataPtr Scene::MakeScratchData() const {
  MjDataPtr d(mj_makeData(model_.get()));
  FORESIGHT_DEMAND(d != nullptr);
  return d;
}

void InstallMujocoHandlers() {
  mju_user_warning = OnMujocoWarning;
  mju_user_error = OnMujocoError;
}

void SetMujocoContext(const std::string& context) {
  std::lock_guard<std::mutex> lock(g_handler_mutex);
  g_context = context;
}

void SetMujocoFatalHook(void (*hook)(const char*)) { g_fatal_hook = hook; }

int MujocoWarningMessageCount() { return g_warning_count.load(); }

std::string LastMujocoWarningMessage() {
  std::lock_guard<std::mutex> lock(g_handler_mutex);
  return g_last_warning;
}

void ResetMujocoWarningMessages() {
  std::lock_guard<std::mutex> lock(g_handler_mutex);
  g_warning_count = 0;
  g_last_warning.clear();
}

int CountDataWarnings(const mjData* d) {
  int n = 0;
  for (int i = 0; i < mjNWARNING; ++i) n += d->warning[i].number;
  return n;
}

}  // namespace foresight::sim
