// Implementation of foresight/sim/scenario.h: strict reading of scenario YAML (yaml-cpp 0.7) and
// writing the resolved scenario back.
#include "foresight/sim/scenario.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <string_view>
#include <utility>

#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/predictor/motion_transform.h"

namespace foresight::sim {

namespace {

// The cameras of the work cell (scene.h).
const std::vector<std::string>& KnownCameras() {
  static const std::vector<std::string> cameras = {"overview", "side", "top"};
  return cameras;
}

// Panda reach (safety.md 9.1) around its shoulder, joint 2, 0.333 m above the base [m].
constexpr double kPandaReach = 0.855;
constexpr double kPandaShoulderHeight = 0.333;
// The replay's keyframe period (25 Hz, replay.h) [s].
constexpr double kReplayKeyframeDt = 0.04;
constexpr double kDegreesToRadians = std::numbers::pi / 180.0;

std::string Join(const std::vector<std::string>& words) {
  std::string out;
  for (const auto& w : words) out += (out.empty() ? "" : ", ") + w;
  return out;
}

std::string Quote(const std::string& s) { return "'" + s + "'"; }

// Reads one document with positions for every message. Keys are reported as paths:
// "controller.reaction_time", "robot.waypoints[1]".
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const YAML::Mark& mark, const std::string& problem) const {
    // yaml-cpp marks are 0-based; a null mark (-1) means "whole document".
    const int line = mark.line >= 0 ? mark.line + 1 : 1;
    const int column = mark.column >= 0 ? mark.column + 1 : 1;
    throw InputError(file_ + ":" + std::to_string(line) + ":" + std::to_string(column) + ": " +
                     problem);
  }

  // Checks that `map` is a mapping whose keys are all in `known`.
  void ExpectMap(const YAML::Node& map, const std::string& path,
                 const std::vector<std::string>& known) const {
    if (!map.IsMap()) {
      Fail(map.Mark(), (path.empty() ? std::string("the scenario") : Quote(path)) +
                           " must be a mapping of keys (known keys: " + Join(known) + ")");
    }
    std::vector<std::string> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
      if (!it->first.IsScalar()) Fail(it->first.Mark(), "keys must be plain words");
      const std::string key = it->first.Scalar();
      // yaml-cpp keeps the first of two equal keys silently; a scenario must not be ambiguous.
      if (std::find(seen.begin(), seen.end(), key) != seen.end()) {
        Fail(it->first.Mark(), "duplicate key " + Quote(Child(path, key)));
      }
      seen.push_back(key);
      if (std::find(known.begin(), known.end(), key) == known.end()) {
        Fail(it->first.Mark(), "unknown key " + Quote(key) + " in " +
                                   (path.empty() ? std::string("the scenario") : path) +
                                   " (known keys: " + Join(known) + ")");
      }
    }
  }

  // The mark of a key in a map (for errors about its value as a whole).
  YAML::Mark KeyMark(const YAML::Node& map, const std::string& key) const {
    for (auto it = map.begin(); it != map.end(); ++it) {
      if (it->first.Scalar() == key) return it->first.Mark();
    }
    return map.Mark();
  }

  static std::string Child(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  YAML::Node Require(const YAML::Node& map, const std::string& path, const std::string& key) const {
    const YAML::Node node = map[key];
    if (!node) {
      Fail(map.Mark(), "missing required key " + Quote(Child(path, key)));
    }
    if (node.IsNull()) Fail(KeyMark(map, key), Quote(Child(path, key)) + " has no value");
    return node;
  }

  static bool Has(const YAML::Node& map, const std::string& key) { return bool(map[key]); }

  double Double(const YAML::Node& node, const std::string& path) const {
    double value = 0.0;
    if (!node.IsScalar()) Fail(node.Mark(), Quote(path) + " must be a number");
    try {
      value = node.as<double>();
    } catch (const YAML::Exception&) {
      Fail(node.Mark(), Quote(path) + " must be a number, got " + Quote(node.Scalar()));
    }
    if (!std::isfinite(value)) {
      Fail(node.Mark(), Quote(path) + " must be a finite number, got " + Quote(node.Scalar()));
    }
    return value;
  }

  long long Integer(const YAML::Node& node, const std::string& path) const {
    if (!node.IsScalar()) Fail(node.Mark(), Quote(path) + " must be an integer");
    try {
      return node.as<long long>();
    } catch (const YAML::Exception&) {
      Fail(node.Mark(), Quote(path) + " must be an integer, got " + Quote(node.Scalar()));
    }
  }

  bool Bool(const YAML::Node& node, const std::string& path) const {
    if (!node.IsScalar()) Fail(node.Mark(), Quote(path) + " must be true or false");
    try {
      return node.as<bool>();
    } catch (const YAML::Exception&) {
      Fail(node.Mark(), Quote(path) + " must be true or false, got " + Quote(node.Scalar()));
    }
  }

  std::string String(const YAML::Node& node, const std::string& path) const {
    if (!node.IsScalar()) Fail(node.Mark(), Quote(path) + " must be a string");
    return node.Scalar();
  }

  Eigen::Vector3d Vector3(const YAML::Node& node, const std::string& path) const {
    if (!node.IsSequence() || node.size() != 3) {
      Fail(node.Mark(), Quote(path) + " must be a list of 3 numbers [x, y, z]");
    }
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v(i) = Double(node[i], path + "[" + std::to_string(i) + "]");
    return v;
  }

  // Range checks: the message names the key and the allowed range.
  void Range(bool ok, const YAML::Node& node, const std::string& path,
             const std::string& requirement) const {
    if (!ok)
      Fail(node.Mark(),
           Quote(path) + " = " + node.Scalar() + " is out of range; " + "must be " + requirement);
  }

  // One of `names`, converted by `convert`.
  template <typename Enum, typename Convert>
  Enum Choice(const YAML::Node& node, const std::string& path,
              const std::vector<std::string>& names, Convert convert) const {
    const std::string s = String(node, path);
    Enum value{};
    if (!convert(s, &value)) {
      Fail(node.Mark(), Quote(path) + " = " + Quote(s) + "; must be one of " + Join(names));
    }
    return value;
  }

  const std::string& file() const { return file_; }

 private:
  std::string file_;
};

const std::vector<std::string> kTopKeys = {
    "name",  "seed",       "physics_timestep", "control_period", "data", "person",
    "robot", "controller", "recording",        "predictor",      "vary", "sensing"};
const std::vector<std::string> kSensingKeys = {"latency", "dropout", "position_noise"};
const std::vector<std::string> kVaryKeys = {"clips",   "start_frame",   "position_x", "position_y",
                                            "yaw_deg", "speed",         "mirror",     "latency",
                                            "dropout", "position_noise"};
const std::vector<std::string> kClipKeys = {"subject", "action", "subaction"};
const std::vector<std::string> kDataKeys = {"subject",  "action", "subaction", "start_frame",
                                            "duration", "speed",  "mirror"};
const std::vector<std::string> kPersonKeys = {"position", "yaw_deg", "apply_root_motion"};
const std::vector<std::string> kRobotKeys = {"base_position", "waypoints", "joint_speed_fraction",
                                             "profile", "dwell_time"};
const std::vector<std::string> kRecordingKeys = {"video", "camera",  "width",  "height",
                                                 "fps",   "overlay", "regions"};
const std::vector<std::string> kPredictorKeys = {
    "forecaster", "model",     "samples",     "sampling",   "update_period",
    "kappa",      "occupancy", "root_motion", "root_model", "root_acceleration_sd",
    "calibration"};
// The controller section: the mode plus every SsmOptions field.
const std::vector<std::string> kSsmDoubleKeys = {
    "human_speed",         "reaction_time",     "braking_deceleration", "max_stop_time",
    "intrusion_distance",  "human_uncertainty", "robot_uncertainty",    "contact_speed_max",
    "alpha_increase_rate", "resume_delay",      "resume_margin",        "resume_alpha"};

// ... and every PredictiveOptions field.
const std::vector<std::string> kPredictiveDoubleKeys = {
    "check_horizon", "stop_hold",         "max_prediction_age", "reroute_alpha",
    "reroute_delay", "reroute_min_alpha", "reroute_min_gain",   "reroute_min_interval",
    "reroute_lift",  "reroute_shift",     "reroute_clear_time"};

std::vector<std::string> ControllerKeys() {
  std::vector<std::string> keys = {
      "mode",          "human_speed_rule", "scaling_law",           "iso_floor",
      "leave_regions", "reroute",          "reroute_max_candidates"};
  keys.insert(keys.end(), kSsmDoubleKeys.begin(), kSsmDoubleKeys.end());
  keys.insert(keys.end(), kPredictiveDoubleKeys.begin(), kPredictiveDoubleKeys.end());
  return keys;
}

double* PredictiveField(PredictiveOptions* o, const std::string& key) {
  if (key == "check_horizon") return &o->check_horizon;
  if (key == "max_prediction_age") return &o->max_prediction_age;
  if (key == "reroute_alpha") return &o->reroute_alpha;
  if (key == "reroute_delay") return &o->reroute_delay;
  if (key == "reroute_min_alpha") return &o->reroute_min_alpha;
  if (key == "reroute_min_gain") return &o->reroute_min_gain;
  if (key == "reroute_min_interval") return &o->reroute_min_interval;
  if (key == "reroute_lift") return &o->reroute_lift;
  if (key == "reroute_shift") return &o->reroute_shift;
  if (key == "reroute_clear_time") return &o->reroute_clear_time;
  if (key == "stop_hold") return &o->stop_hold;
  FORESIGHT_DEMAND(false);
  return nullptr;
}

double* SsmField(SsmOptions* o, const std::string& key) {
  if (key == "human_speed") return &o->human_speed;
  if (key == "reaction_time") return &o->reaction_time;
  if (key == "braking_deceleration") return &o->braking_deceleration;
  if (key == "max_stop_time") return &o->max_stop_time;
  if (key == "intrusion_distance") return &o->intrusion_distance;
  if (key == "human_uncertainty") return &o->human_uncertainty;
  if (key == "robot_uncertainty") return &o->robot_uncertainty;
  if (key == "contact_speed_max") return &o->contact_speed_max;
  if (key == "alpha_increase_rate") return &o->alpha_increase_rate;
  if (key == "resume_delay") return &o->resume_delay;
  if (key == "resume_margin") return &o->resume_margin;
  if (key == "resume_alpha") return &o->resume_alpha;
  return nullptr;
}

// That the recording exists under data_root and holds `duration` from `start_frame`: the replay
// (replay.h) uses the even archive frames as 25 Hz keyframes from start_frame and needs the one
// at or after the end. Frames count in the clip replayed at `speed` (WarpMotion).
void CheckRecording(const Reader& r, const YAML::Mark& clip_mark, const YAML::Mark& length_mark,
                    const std::string& clip_keys, const std::filesystem::path& data_root,
                    const SequenceId& sequence, long long start_frame, const std::string& start_key,
                    double duration, double speed) {
  if (!FindSequenceFile(data_root, sequence)) {
    r.Fail(clip_mark, "recording " + sequence.ToString() + " (" + clip_keys + ") not found under " +
                          (data_root / "dataset").string());
  }
  const int num_frames = WarpedFrameCount(ReadMotion(data_root, sequence).num_frames(), speed);
  const int num_keyframes = static_cast<int>(std::ceil(duration / kReplayKeyframeDt - 1e-9)) + 1;
  const long long last_frame = start_frame + 2LL * (num_keyframes - 1);
  if (last_frame >= num_frames) {
    std::ostringstream out;
    out << "'data.duration' = " << duration << " s from " << start_key << " = " << start_frame
        << " is out of range: " << sequence.ToString() << " has " << num_frames << " frames (50 Hz";
    if (speed != 1.0) out << " at speed " << speed;
    out << ") and this needs frame " << last_frame;
    r.Fail(length_mark, out.str());
  }
}

void ReadData(const Reader& r, const YAML::Node& node, const std::filesystem::path& data_root,
              DataSourceOptions* data) {
  const std::string path = "data";
  r.ExpectMap(node, path, kDataKeys);
  const YAML::Node subject = r.Require(node, path, "subject");
  data->sequence.subject = r.String(subject, "data.subject");
  const auto& subjects = ArchiveSubjects();
  if (std::find(subjects.begin(), subjects.end(), data->sequence.subject) == subjects.end()) {
    r.Fail(subject.Mark(), "'data.subject' = " + Quote(data->sequence.subject) +
                               "; must be one of " + Join(subjects));
  }
  const YAML::Node action = r.Require(node, path, "action");
  data->sequence.action = r.String(action, "data.action");
  const auto& actions = ArchiveActions();
  if (std::find(actions.begin(), actions.end(), data->sequence.action) == actions.end()) {
    r.Fail(action.Mark(),
           "'data.action' = " + Quote(data->sequence.action) + "; must be one of " + Join(actions));
  }
  if (Reader::Has(node, "subaction")) {
    const YAML::Node n = node["subaction"];
    const long long v = r.Integer(n, "data.subaction");
    r.Range(v == 1 || v == 2, n, "data.subaction", "1 or 2");
    data->sequence.subaction = static_cast<int>(v);
  }
  if (Reader::Has(node, "start_frame")) {
    const YAML::Node n = node["start_frame"];
    const long long v = r.Integer(n, "data.start_frame");
    r.Range(v >= 0 && v <= 1000000, n, "data.start_frame", "in [0, 1000000]");
    data->start_frame = static_cast<int>(v);
  }
  const YAML::Node duration = r.Require(node, path, "duration");
  data->duration = r.Double(duration, "data.duration");
  r.Range(data->duration > 0.0 && data->duration <= 3600.0, duration, "data.duration",
          "in (0, 3600] s");
  if (Reader::Has(node, "speed")) {
    const YAML::Node n = node["speed"];
    data->speed = r.Double(n, "data.speed");
    r.Range(data->speed >= kMinReplaySpeed && data->speed <= kMaxReplaySpeed, n, "data.speed",
            "in [0.25, 4]");
  }
  if (Reader::Has(node, "mirror")) data->mirror = r.Bool(node["mirror"], "data.mirror");
  if (data_root.empty()) return;
  CheckRecording(r, subject.Mark(), duration.Mark(), "data.subject, data.action, data.subaction",
                 data_root, data->sequence, data->start_frame, "'data.start_frame'", data->duration,
                 data->speed);
}

void ReadPerson(const Reader& r, const YAML::Node& node, PersonOptions* person) {
  const std::string path = "person";
  r.ExpectMap(node, path, kPersonKeys);
  const YAML::Node position = r.Require(node, path, "position");
  person->position = r.Vector3(position, "person.position");
  if (person->position.cwiseAbs().maxCoeff() > 50.0) {
    r.Fail(position.Mark(),
           "'person.position' is out of range; each coordinate must be within "
           "50 m of the origin");
  }
  if (Reader::Has(node, "yaw_deg")) {
    const YAML::Node n = node["yaw_deg"];
    const double yaw_deg = r.Double(n, "person.yaw_deg");
    r.Range(std::abs(yaw_deg) <= 360.0, n, "person.yaw_deg", "in [-360, 360] deg");
    person->yaw = yaw_deg * kDegreesToRadians;
  }
  if (Reader::Has(node, "apply_root_motion")) {
    person->apply_root_motion = r.Bool(node["apply_root_motion"], "person.apply_root_motion");
  }
}

void ReadRobot(const Reader& r, const YAML::Node& node, RobotTaskOptions* robot) {
  const std::string path = "robot";
  r.ExpectMap(node, path, kRobotKeys);
  if (Reader::Has(node, "base_position")) {
    robot->base_position = r.Vector3(node["base_position"], "robot.base_position");
  }
  const YAML::Node waypoints = r.Require(node, path, "waypoints");
  if (!waypoints.IsSequence() || waypoints.size() < 2) {
    r.Fail(waypoints.Mark(),
           "'robot.waypoints' must be a list of at least 2 positions "
           "[x, y, z]");
  }
  const Eigen::Vector3d shoulder =
      robot->base_position + Eigen::Vector3d(0.0, 0.0, kPandaShoulderHeight);
  robot->waypoints.clear();
  for (size_t i = 0; i < waypoints.size(); ++i) {
    const std::string key = "robot.waypoints[" + std::to_string(i) + "]";
    const Eigen::Vector3d p = r.Vector3(waypoints[i], key);
    const double reach = (p - shoulder).norm();
    if (reach > kPandaReach) {
      std::ostringstream out;
      out << Quote(key) << " is out of range: " << reach << " m from the robot's shoulder "
          << "(base_position + 0.333 m z), beyond the Panda's reach of " << kPandaReach << " m";
      r.Fail(waypoints[i].Mark(), out.str());
    }
    if (p.z() < robot->base_position.z()) {
      r.Fail(waypoints[i].Mark(),
             Quote(key) + " is out of range: below the robot base (the table top)");
    }
    robot->waypoints.push_back(p);
  }
  if (Reader::Has(node, "joint_speed_fraction")) {
    const YAML::Node n = node["joint_speed_fraction"];
    robot->joint_speed_fraction = r.Double(n, "robot.joint_speed_fraction");
    r.Range(robot->joint_speed_fraction > 0.0 && robot->joint_speed_fraction <= 1.0, n,
            "robot.joint_speed_fraction", "in (0, 1]");
  }
  if (Reader::Has(node, "profile")) {
    robot->profile = r.Choice<SegmentProfile>(node["profile"], "robot.profile",
                                              {"quintic", "trapezoidal"}, StringToSegmentProfile);
  }
  if (Reader::Has(node, "dwell_time")) {
    const YAML::Node n = node["dwell_time"];
    robot->dwell_time = r.Double(n, "robot.dwell_time");
    r.Range(robot->dwell_time >= 0.0 && robot->dwell_time <= 60.0, n, "robot.dwell_time",
            "in [0, 60] s");
  }
}

void ReadController(const Reader& r, const YAML::Node& node, ControllerOptions* controller) {
  const std::string path = "controller";
  r.ExpectMap(node, path, ControllerKeys());
  if (Reader::Has(node, "mode")) {
    controller->mode = r.Choice<ControllerMode>(
        node["mode"], "controller.mode", {"none", "reactive", "constant_velocity", "gp", "oracle"},
        StringToControllerMode);
  }
  SsmOptions& ssm = controller->ssm;
  if (Reader::Has(node, "human_speed_rule")) {
    ssm.human_speed_rule =
        r.Choice<HumanSpeedRule>(node["human_speed_rule"], "controller.human_speed_rule",
                                 {"fixed", "iso13855"}, StringToHumanSpeedRule);
  }
  if (Reader::Has(node, "scaling_law")) {
    ssm.scaling_law = r.Choice<ScalingLaw>(node["scaling_law"], "controller.scaling_law",
                                           {"linear", "exact"}, StringToScalingLaw);
  }
  for (const std::string& key : kSsmDoubleKeys) {
    if (Reader::Has(node, key)) *SsmField(&ssm, key) = r.Double(node[key], path + "." + key);
  }
  PredictiveOptions& predictive = controller->predictive;
  for (const std::string& key : kPredictiveDoubleKeys) {
    if (Reader::Has(node, key)) {
      *PredictiveField(&predictive, key) = r.Double(node[key], path + "." + key);
    }
  }
  if (Reader::Has(node, "iso_floor")) {
    predictive.iso_floor = r.Bool(node["iso_floor"], path + ".iso_floor");
  }
  if (Reader::Has(node, "leave_regions")) {
    predictive.leave_regions = r.Bool(node["leave_regions"], path + ".leave_regions");
  }
  if (Reader::Has(node, "reroute")) predictive.reroute = r.Bool(node["reroute"], path + ".reroute");
  if (Reader::Has(node, "reroute_max_candidates")) {
    // Clamped before narrowing, so that the range check below sees 4294967298 and not 2.
    predictive.reroute_max_candidates = static_cast<int>(std::clamp<long long>(
        r.Integer(node["reroute_max_candidates"], path + ".reroute_max_candidates"),
        std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
  }
  std::string error;
  if (!ssm.IsValid(&error) || !predictive.IsValid(&error)) {
    // "SsmOptions::<key> = <value>; must be <range>": point at that key's value.
    const size_t begin = error.find("::") + 2;
    const size_t end = error.find(' ', begin);
    const std::string key = error.substr(begin, end - begin);
    const YAML::Node value = node[key];
    const size_t must = error.find("must be");
    r.Fail(value ? value.Mark() : node.Mark(),
           Quote(path + "." + key) + " = " + (value ? value.Scalar() : std::string("?")) +
               " is out of range; " + (must == std::string::npos ? error : error.substr(must)));
  }
}

void ReadRecording(const Reader& r, const YAML::Node& node, RecordingOptions* recording) {
  const std::string path = "recording";
  r.ExpectMap(node, path, kRecordingKeys);
  if (Reader::Has(node, "video")) recording->video = r.Bool(node["video"], "recording.video");
  if (Reader::Has(node, "overlay")) {
    recording->overlay = r.Bool(node["overlay"], "recording.overlay");
  }
  if (Reader::Has(node, "regions")) {
    recording->regions = r.Bool(node["regions"], "recording.regions");
  }
  if (Reader::Has(node, "camera")) {
    const YAML::Node n = node["camera"];
    recording->camera = r.String(n, "recording.camera");
    const auto& cameras = KnownCameras();
    if (std::find(cameras.begin(), cameras.end(), recording->camera) == cameras.end()) {
      r.Fail(n.Mark(), "'recording.camera' = " + Quote(recording->camera) + "; must be one of " +
                           Join(cameras));
    }
  }
  for (const char* key : {"width", "height"}) {
    if (!Reader::Has(node, key)) continue;
    const YAML::Node n = node[key];
    const std::string name = std::string("recording.") + key;
    const long long v = r.Integer(n, name);
    r.Range(v >= 16 && v <= 4096 && v % 2 == 0, n, name, "even and in [16, 4096] px");
    (std::string_view(key) == "width" ? recording->width : recording->height) = static_cast<int>(v);
  }
  if (Reader::Has(node, "fps")) {
    const YAML::Node n = node["fps"];
    recording->fps = r.Double(n, "recording.fps");
    r.Range(recording->fps > 0.0 && recording->fps <= 120.0, n, "recording.fps", "in (0, 120]");
  }
}

bool StringToSamplingModeBool(std::string_view name, SamplingMode* mode) {
  if (name == "coherent") {
    *mode = SamplingMode::kCoherent;
  } else if (name == "independent") {
    *mode = SamplingMode::kIndependent;
  } else {
    return false;
  }
  return true;
}

// update_period is checked against control_period by the caller (both must be known).
void ReadPredictor(const Reader& r, const YAML::Node& node, PredictorOptions* predictor) {
  const std::string path = "predictor";
  r.ExpectMap(node, path, kPredictorKeys);
  if (Reader::Has(node, "forecaster")) {
    predictor->forecaster = r.Choice<ForecasterKind>(node["forecaster"], "predictor.forecaster",
                                                     {"gp", "none"}, StringToForecasterKind);
  }
  if (Reader::Has(node, "model")) {
    const YAML::Node n = node["model"];
    // An empty value (`model:` or `model: ""`) means the default model.
    predictor->model = n.IsNull() ? std::string() : r.String(n, "predictor.model");
  }
  if (Reader::Has(node, "samples")) {
    const YAML::Node n = node["samples"];
    const long long v = r.Integer(n, "predictor.samples");
    r.Range(v >= 1 && v <= 10000, n, "predictor.samples", "in [1, 10000]");
    predictor->samples = static_cast<int>(v);
  }
  if (Reader::Has(node, "sampling")) {
    predictor->sampling =
        r.Choice<SamplingMode>(node["sampling"], "predictor.sampling", {"coherent", "independent"},
                               StringToSamplingModeBool);
  }
  if (Reader::Has(node, "update_period")) {
    const YAML::Node n = node["update_period"];
    predictor->update_period = r.Double(n, "predictor.update_period");
    r.Range(predictor->update_period > 0.0 && predictor->update_period <= 1.0, n,
            "predictor.update_period", "in (0, 1] s");
  }
  if (Reader::Has(node, "kappa")) {
    const YAML::Node n = node["kappa"];
    predictor->kappa = r.Double(n, "predictor.kappa");
    r.Range(predictor->kappa > 0.0 && predictor->kappa <= 10.0, n, "predictor.kappa", "in (0, 10]");
  }
  if (Reader::Has(node, "root_motion")) {
    predictor->root_motion = r.Bool(node["root_motion"], "predictor.root_motion");
  }
  if (Reader::Has(node, "occupancy")) {
    const std::vector<std::string> names = {"linearized", "sampled"};
    predictor->occupancy =
        r.Choice<std::string>(node["occupancy"], "predictor.occupancy", names,
                              [&](const std::string& v, std::string* out) {
                                *out = v;
                                return std::find(names.begin(), names.end(), v) != names.end();
                              });
  }
  if (Reader::Has(node, "root_model")) {
    const std::vector<std::string> names = {"auto", "learned", "constant_velocity"};
    predictor->root_model =
        r.Choice<std::string>(node["root_model"], "predictor.root_model", names,
                              [&](const std::string& v, std::string* out) {
                                *out = v;
                                return std::find(names.begin(), names.end(), v) != names.end();
                              });
  }
  if (Reader::Has(node, "calibration")) {
    const YAML::Node n = node["calibration"];
    if (!n.IsSequence()) r.Fail(n.Mark(), "'predictor.calibration' must be a list of numbers >= 1");
    for (size_t k = 0; k < n.size(); ++k) {
      const std::string name = "predictor.calibration[" + std::to_string(k) + "]";
      const double c = r.Double(n[k], name);
      r.Range(c >= 1.0 && c <= 10.0, n[k], name, "in [1, 10]");
      predictor->calibration.push_back(c);
    }
    const size_t count = predictor->calibration.size();
    if (count > 1 && count != 50) {
      r.Fail(n.Mark(), "'predictor.calibration' has " + std::to_string(count) +
                           " values; give none, one, or one per predicted step (50)");
    }
  }
  if (Reader::Has(node, "root_acceleration_sd")) {
    const YAML::Node n = node["root_acceleration_sd"];
    predictor->root_acceleration_sd = r.Double(n, "predictor.root_acceleration_sd");
    r.Range(predictor->root_acceleration_sd >= 0.0 && predictor->root_acceleration_sd <= 10.0, n,
            "predictor.root_acceleration_sd", "in [0, 10] m/s^2");
  }
}

}  // namespace

// Z_d with a position noise of sd per axis: at least its 95 % radius.
double DerivedHumanUncertainty(double human_uncertainty, double sd) {
  return std::max(human_uncertainty, kPositionNoiseKappa * sd);
}

// The whole 25 Hz frames [first, last] a latency range holds (first > last: none).
std::pair<long long, long long> LatencyFrames(const DrawRange& latency) {
  return {static_cast<long long>(std::ceil(latency.lo / kReplayKeyframeDt - 1e-6)),
          static_cast<long long>(std::floor(latency.hi / kReplayKeyframeDt + 1e-6))};
}

// [lo, hi] with lo <= hi, both within [min, max].
DrawRange ReadRange(const Reader& r, const YAML::Node& node, const std::string& path, double min,
                    double max, const std::string& unit) {
  if (!node.IsSequence() || node.size() != 2) {
    r.Fail(node.Mark(), Quote(path) + " must be a range [lo, hi]");
  }
  DrawRange range{r.Double(node[0], path + "[0]"), r.Double(node[1], path + "[1]")};
  if (range.lo > range.hi) {
    r.Fail(node.Mark(), Quote(path) + " = [" + node[0].Scalar() + ", " + node[1].Scalar() +
                            "] is empty; lo must be <= hi");
  }
  if (range.lo < min || range.hi > max) {
    std::ostringstream out;
    out << Quote(path) << " = [" << node[0].Scalar() << ", " << node[1].Scalar()
        << "] is out of range; must be within [" << min << ", " << max << "]" << unit;
    r.Fail(node.Mark(), out.str());
  }
  return range;
}

SequenceId ReadClip(const Reader& r, const YAML::Node& node, const std::string& path) {
  r.ExpectMap(node, path, kClipKeys);
  SequenceId clip;
  const YAML::Node subject = r.Require(node, path, "subject");
  clip.subject = r.String(subject, path + ".subject");
  const auto& subjects = ArchiveSubjects();
  if (std::find(subjects.begin(), subjects.end(), clip.subject) == subjects.end()) {
    r.Fail(subject.Mark(), Quote(path + ".subject") + " = " + Quote(clip.subject) +
                               "; must be one of " + Join(subjects));
  }
  const YAML::Node action = r.Require(node, path, "action");
  clip.action = r.String(action, path + ".action");
  const auto& actions = ArchiveActions();
  if (std::find(actions.begin(), actions.end(), clip.action) == actions.end()) {
    r.Fail(action.Mark(), Quote(path + ".action") + " = " + Quote(clip.action) +
                              "; must be one of " + Join(actions));
  }
  if (Reader::Has(node, "subaction")) {
    const YAML::Node n = node["subaction"];
    const long long v = r.Integer(n, path + ".subaction");
    r.Range(v == 1 || v == 2, n, path + ".subaction", "1 or 2");
    clip.subaction = static_cast<int>(v);
  }
  return clip;
}

void ReadVary(const Reader& r, const YAML::Node& node, const std::filesystem::path& data_root,
              const Scenario& s, ScenarioVariations* vary) {
  const std::string path = "vary";
  r.ExpectMap(node, path, kVaryKeys);
  if (Reader::Has(node, "clips")) {
    const YAML::Node n = node["clips"];
    if (!n.IsSequence() || n.size() == 0) {
      r.Fail(n.Mark(), "'vary.clips' must be a non-empty list of {subject, action, subaction}");
    }
    for (std::size_t i = 0; i < n.size(); ++i)
      vary->clips.push_back(ReadClip(r, n[i], "vary.clips[" + std::to_string(i) + "]"));
  }
  if (Reader::Has(node, "start_frame")) {
    vary->start_frame = ReadRange(r, node["start_frame"], "vary.start_frame", 0, 1000000, "");
    // The run draws a whole frame in [ceil(lo), floor(hi)] (DrawScenarioVariations), and
    // uniform_int_distribution has no answer for an empty range ([0.5, 0.7]).
    if (std::ceil(vary->start_frame->lo) > std::floor(vary->start_frame->hi)) {
      const YAML::Node n = node["start_frame"];
      r.Fail(n.Mark(), "'vary.start_frame' = [" + n[0].Scalar() + ", " + n[1].Scalar() +
                           "] holds no whole frame; it must include one");
    }
  }
  if (Reader::Has(node, "position_x")) {
    vary->position_x = ReadRange(r, node["position_x"], "vary.position_x", -50, 50, " m");
  }
  if (Reader::Has(node, "position_y")) {
    vary->position_y = ReadRange(r, node["position_y"], "vary.position_y", -50, 50, " m");
  }
  if (Reader::Has(node, "yaw_deg")) {
    const DrawRange deg = ReadRange(r, node["yaw_deg"], "vary.yaw_deg", -360, 360, " deg");
    vary->yaw = DrawRange{deg.lo * kDegreesToRadians, deg.hi * kDegreesToRadians};
  }
  if (Reader::Has(node, "speed")) {
    vary->speed = ReadRange(r, node["speed"], "vary.speed", kMinReplaySpeed, kMaxReplaySpeed,
                            " (replay speed)");
  }
  if (Reader::Has(node, "mirror")) {
    const YAML::Node n = node["mirror"];
    vary->mirror = r.Double(n, "vary.mirror");
    r.Range(*vary->mirror >= 0.0 && *vary->mirror <= 1.0, n, "vary.mirror",
            "a probability in [0, 1]");
  }
  if (Reader::Has(node, "latency")) {
    vary->latency = ReadRange(r, node["latency"], "vary.latency", 0, 1, " s");
    if (const auto [first, last] = LatencyFrames(*vary->latency); first > last) {
      const YAML::Node n = node["latency"];
      r.Fail(n.Mark(), "'vary.latency' = [" + n[0].Scalar() + ", " + n[1].Scalar() +
                           "] holds no multiple of 0.04 s (25 Hz frames); it must include one");
    }
  }
  if (Reader::Has(node, "dropout")) {
    vary->dropout = ReadRange(r, node["dropout"], "vary.dropout", 0, 0.9, "");
  }
  if (Reader::Has(node, "position_noise")) {
    vary->position_noise =
        ReadRange(r, node["position_noise"], "vary.position_noise", 0, 0.2, " m");
  }
  if (data_root.empty()) return;
  // The fastest replay is the shortest.
  const double speed = vary->speed ? vary->speed->hi : s.data.speed;
  // Every clip the run may draw must hold the run from the latest start frame it may draw.
  const long long latest = vary->start_frame
                               ? static_cast<long long>(std::floor(vary->start_frame->hi))
                               : s.data.start_frame;
  const std::string start_key =
      vary->start_frame ? std::string("the largest 'vary.start_frame'") : "'data.start_frame'";
  const YAML::Mark length_mark = vary->start_frame ? node["start_frame"].Mark() : node.Mark();
  if (vary->clips.empty()) {
    if (vary->start_frame || vary->speed) {
      CheckRecording(r, node.Mark(), length_mark, "data.subject, data.action, data.subaction",
                     data_root, s.data.sequence, latest, start_key, s.data.duration, speed);
    }
    return;
  }
  for (std::size_t i = 0; i < vary->clips.size(); ++i) {
    const YAML::Node clip = node["clips"][i];
    CheckRecording(r, clip.Mark(), clip.Mark(), "vary.clips[" + std::to_string(i) + "]", data_root,
                   vary->clips[i], latest, start_key, s.data.duration, speed);
  }
}

const char* ForecasterKindToString(ForecasterKind kind) {
  switch (kind) {
    case ForecasterKind::kNone:
      return "none";
    case ForecasterKind::kGp:
      return "gp";
  }
  return "?";
}

bool StringToForecasterKind(std::string_view name, ForecasterKind* kind) {
  if (name == "none") {
    *kind = ForecasterKind::kNone;
  } else if (name == "gp") {
    *kind = ForecasterKind::kGp;
  } else {
    return false;
  }
  return true;
}

Scenario ParseScenario(const std::string& yaml_text, const std::filesystem::path& path_for_errors,
                       const std::filesystem::path& data_root) {
  const Reader r(path_for_errors.string());
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::ParserException& e) {
    r.Fail(e.mark, "YAML syntax error: " + e.msg);
  }
  Scenario s;
  s.source = path_for_errors;
  s.name = path_for_errors.stem().string();
  if (!root || root.IsNull()) {
    r.Fail(YAML::Mark::null_mark(), "the scenario is empty (known keys: " + Join(kTopKeys) + ")");
  }
  r.ExpectMap(root, "", kTopKeys);
  if (Reader::Has(root, "name")) {
    const YAML::Node n = root["name"];
    s.name = r.String(n, "name");
    if (s.name.empty()) r.Fail(n.Mark(), "'name' must not be empty");
  }
  if (Reader::Has(root, "seed")) {
    const YAML::Node n = root["seed"];
    const long long seed = r.Integer(n, "seed");
    r.Range(seed >= 0, n, "seed", ">= 0");
    s.seed = static_cast<std::uint64_t>(seed);
  }
  if (Reader::Has(root, "physics_timestep")) {
    const YAML::Node n = root["physics_timestep"];
    s.physics_timestep = r.Double(n, "physics_timestep");
    r.Range(s.physics_timestep > 0.0 && s.physics_timestep <= 0.01, n, "physics_timestep",
            "in (0, 0.01] s");
  }
  if (Reader::Has(root, "control_period")) {
    const YAML::Node n = root["control_period"];
    s.control_period = r.Double(n, "control_period");
    r.Range(s.control_period > 0.0 && s.control_period <= 0.1, n, "control_period",
            "in (0, 0.1] s");
  }
  {
    const double ratio = s.control_period / s.physics_timestep;
    const YAML::Node n = Reader::Has(root, "control_period")     ? root["control_period"]
                         : Reader::Has(root, "physics_timestep") ? root["physics_timestep"]
                                                                 : root;
    if (ratio < 1.0 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-6) {
      std::ostringstream out;
      out << "'control_period' = " << s.control_period << " is out of range; must be a "
          << "whole multiple of physics_timestep = " << s.physics_timestep;
      r.Fail(n.Mark(), out.str());
    }
  }
  ReadData(r, r.Require(root, "", "data"), data_root, &s.data);
  ReadPerson(r, r.Require(root, "", "person"), &s.person);
  ReadRobot(r, r.Require(root, "", "robot"), &s.robot);
  if (Reader::Has(root, "vary")) ReadVary(r, root["vary"], data_root, s, &s.vary);
  if (Reader::Has(root, "sensing")) {
    const YAML::Node node = root["sensing"];
    r.ExpectMap(node, "sensing", kSensingKeys);
    if (Reader::Has(node, "latency")) {
      const YAML::Node n = node["latency"];
      s.sensing.latency = r.Double(n, "sensing.latency");
      const double frames = s.sensing.latency / kReplayKeyframeDt;
      r.Range(s.sensing.latency >= 0.0 && s.sensing.latency <= 1.0 &&
                  std::abs(frames - std::round(frames)) < 1e-6,
              n, "sensing.latency", "a multiple of 0.04 s in [0, 1] s (25 Hz frames)");
    }
    if (Reader::Has(node, "dropout")) {
      const YAML::Node n = node["dropout"];
      s.sensing.dropout = r.Double(n, "sensing.dropout");
      r.Range(s.sensing.dropout >= 0.0 && s.sensing.dropout <= 0.9, n, "sensing.dropout",
              "in [0, 0.9]");
    }
    if (Reader::Has(node, "position_noise")) {
      const YAML::Node n = node["position_noise"];
      s.sensing.position_noise = r.Double(n, "sensing.position_noise");
      r.Range(s.sensing.position_noise >= 0.0 && s.sensing.position_noise <= 0.2, n,
              "sensing.position_noise", "in [0, 0.2] m");
    }
  }
  if (Reader::Has(root, "controller")) ReadController(r, root["controller"], &s.controller);
  // Z_d is the uncertainty of the observed position: with noise, the noise's 95 % radius
  // (2.80 sd per axis) unless the scenario gives Z_d itself; a drawn noise derives it when drawn.
  const bool zd_given =
      Reader::Has(root, "controller") && Reader::Has(root["controller"], "human_uncertainty");
  if (!zd_given) {
    s.controller.ssm.human_uncertainty =
        DerivedHumanUncertainty(s.controller.ssm.human_uncertainty, s.sensing.position_noise);
    s.vary.derive_human_uncertainty = s.vary.position_noise.has_value();
  }
  if (Reader::Has(root, "recording")) ReadRecording(r, root["recording"], &s.recording);
  const YAML::Node predictor_node = root["predictor"];
  if (predictor_node) ReadPredictor(r, predictor_node, &s.predictor);
  if (predictor_node && Reader::Has(predictor_node, "update_period")) {
    // The predictor updates on control steps.
    const double ratio = s.predictor.update_period / s.control_period;
    if (ratio < 1.0 - 1e-9 || std::abs(ratio - std::round(ratio)) > 1e-6) {
      std::ostringstream out;
      out << "'predictor.update_period' = " << s.predictor.update_period
          << " is out of range; must be a whole multiple of control_period = " << s.control_period;
      r.Fail(predictor_node["update_period"].Mark(), out.str());
    }
  } else {
    // The default (25 Hz, like the data) rounded to a whole number of control periods.
    s.predictor.update_period =
        std::max(1.0, std::round(s.predictor.update_period / s.control_period)) * s.control_period;
  }
  if (s.controller.mode == ControllerMode::kGp && s.predictor.forecaster != ForecasterKind::kGp) {
    const YAML::Node mode = root["controller"]["mode"];
    r.Fail(mode ? mode.Mark() : root.Mark(),
           "'controller.mode' = gp needs 'predictor.forecaster' = gp (it acts on the GP forecast)");
  }
  return s;
}

Scenario ReadScenario(const std::filesystem::path& path, const std::filesystem::path& data_root) {
  return ParseScenario(ReadFile(path), path, data_root);
}

namespace {

// The shortest text that reads back as the same double (to_chars), emitted as a plain scalar.
std::string YamlNum(double x) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof(buffer), x);
  FORESIGHT_DEMAND(result.ec == std::errc());
  return std::string(buffer, result.ptr);
}

void EmitVector(YAML::Emitter& out, const Eigen::Vector3d& v) {
  out << YAML::Flow << YAML::BeginSeq << YamlNum(v.x()) << YamlNum(v.y()) << YamlNum(v.z())
      << YAML::EndSeq;
}

}  // namespace

Motion ReplayedMotion(Motion clip, const DataSourceOptions& data) {
  if (data.mirror) clip = MirrorMotion(clip);
  if (data.speed != 1.0) clip = WarpMotion(clip, data.speed);
  return clip;
}

Scenario DrawScenarioVariations(const Scenario& scenario) {
  Scenario s = scenario;
  const ScenarioVariations& vary = scenario.vary;
  // Its own stream of the seed (the predictor's sampling uses the seed too).
  std::mt19937_64 rng(scenario.seed ^ 0x5eed5ce7a210ULL);
  auto uniform = [&](const DrawRange& range) {
    return range.lo + (range.hi - range.lo) * std::uniform_real_distribution<double>(0, 1)(rng);
  };
  if (!vary.clips.empty()) {
    const auto i = std::uniform_int_distribution<std::size_t>(0, vary.clips.size() - 1)(rng);
    s.data.sequence = vary.clips[i];
  }
  if (vary.start_frame) {
    s.data.start_frame = static_cast<int>(std::uniform_int_distribution<long long>(
        static_cast<long long>(std::ceil(vary.start_frame->lo)),
        static_cast<long long>(std::floor(vary.start_frame->hi)))(rng));
  }
  if (vary.position_x) s.person.position.x() = uniform(*vary.position_x);
  if (vary.position_y) s.person.position.y() = uniform(*vary.position_y);
  if (vary.yaw) s.person.yaw = uniform(*vary.yaw);
  if (vary.speed) s.data.speed = uniform(*vary.speed);
  if (vary.mirror) s.data.mirror = std::uniform_real_distribution<double>(0, 1)(rng) < *vary.mirror;
  if (vary.latency) {
    const auto [first, last] = LatencyFrames(*vary.latency);
    s.sensing.latency =
        kReplayKeyframeDt *
        static_cast<double>(std::uniform_int_distribution<long long>(first, last)(rng));
  }
  if (vary.dropout) s.sensing.dropout = uniform(*vary.dropout);
  if (vary.position_noise) {
    s.sensing.position_noise = uniform(*vary.position_noise);
    if (vary.derive_human_uncertainty) {
      s.controller.ssm.human_uncertainty =
          DerivedHumanUncertainty(s.controller.ssm.human_uncertainty, s.sensing.position_noise);
    }
  }
  s.vary = {};
  return s;
}

std::string WriteScenarioYaml(const Scenario& s) {
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value << YAML::DoubleQuoted << s.name;
  out << YAML::Key << "seed" << YAML::Value << s.seed;
  out << YAML::Key << "physics_timestep" << YAML::Value << YamlNum(s.physics_timestep);
  out << YAML::Key << "control_period" << YAML::Value << YamlNum(s.control_period);

  out << YAML::Key << "data" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "subject" << YAML::Value << s.data.sequence.subject;
  out << YAML::Key << "action" << YAML::Value << s.data.sequence.action;
  out << YAML::Key << "subaction" << YAML::Value << s.data.sequence.subaction;
  out << YAML::Key << "start_frame" << YAML::Value << s.data.start_frame;
  out << YAML::Key << "duration" << YAML::Value << YamlNum(s.data.duration);
  out << YAML::Key << "speed" << YAML::Value << YamlNum(s.data.speed);
  out << YAML::Key << "mirror" << YAML::Value << s.data.mirror;
  out << YAML::EndMap;

  out << YAML::Key << "person" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "position" << YAML::Value;
  EmitVector(out, s.person.position);
  out << YAML::Key << "yaw_deg" << YAML::Value << YamlNum(s.person.yaw / kDegreesToRadians);
  out << YAML::Key << "apply_root_motion" << YAML::Value << s.person.apply_root_motion;
  out << YAML::EndMap;

  out << YAML::Key << "robot" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "base_position" << YAML::Value;
  EmitVector(out, s.robot.base_position);
  out << YAML::Key << "waypoints" << YAML::Value << YAML::BeginSeq;
  for (const auto& p : s.robot.waypoints) EmitVector(out, p);
  out << YAML::EndSeq;
  out << YAML::Key << "joint_speed_fraction" << YAML::Value
      << YamlNum(s.robot.joint_speed_fraction);
  out << YAML::Key << "profile" << YAML::Value << SegmentProfileToString(s.robot.profile);
  out << YAML::Key << "dwell_time" << YAML::Value << YamlNum(s.robot.dwell_time);
  out << YAML::EndMap;

  out << YAML::Key << "controller" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "mode" << YAML::Value << ControllerModeToString(s.controller.mode);
  SsmOptions ssm = s.controller.ssm;
  out << YAML::Key << "human_speed_rule" << YAML::Value
      << HumanSpeedRuleToString(ssm.human_speed_rule);
  out << YAML::Key << "scaling_law" << YAML::Value << ScalingLawToString(ssm.scaling_law);
  for (const std::string& key : kSsmDoubleKeys) {
    // Still to be derived from a drawn noise: read back, it must be derived again.
    if (key == "human_uncertainty" && s.vary.derive_human_uncertainty) continue;
    out << YAML::Key << key << YAML::Value << YamlNum(*SsmField(&ssm, key));
  }
  PredictiveOptions predictive = s.controller.predictive;
  out << YAML::Key << "iso_floor" << YAML::Value << predictive.iso_floor;
  out << YAML::Key << "leave_regions" << YAML::Value << predictive.leave_regions;
  out << YAML::Key << "reroute" << YAML::Value << predictive.reroute;
  out << YAML::Key << "reroute_max_candidates" << YAML::Value << predictive.reroute_max_candidates;
  for (const std::string& key : kPredictiveDoubleKeys) {
    out << YAML::Key << key << YAML::Value << YamlNum(*PredictiveField(&predictive, key));
  }
  out << YAML::EndMap;

  out << YAML::Key << "recording" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "video" << YAML::Value << s.recording.video;
  out << YAML::Key << "camera" << YAML::Value << s.recording.camera;
  out << YAML::Key << "width" << YAML::Value << s.recording.width;
  out << YAML::Key << "height" << YAML::Value << s.recording.height;
  out << YAML::Key << "fps" << YAML::Value << YamlNum(s.recording.fps);
  out << YAML::Key << "overlay" << YAML::Value << s.recording.overlay;
  out << YAML::Key << "regions" << YAML::Value << s.recording.regions;
  out << YAML::EndMap;

  out << YAML::Key << "predictor" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "forecaster" << YAML::Value << ForecasterKindToString(s.predictor.forecaster);
  out << YAML::Key << "model" << YAML::Value << YAML::DoubleQuoted << s.predictor.model;
  out << YAML::Key << "occupancy" << YAML::Value << s.predictor.occupancy;
  out << YAML::Key << "samples" << YAML::Value << s.predictor.samples;
  out << YAML::Key << "sampling" << YAML::Value << SamplingModeToString(s.predictor.sampling);
  out << YAML::Key << "update_period" << YAML::Value << YamlNum(s.predictor.update_period);
  out << YAML::Key << "kappa" << YAML::Value << YamlNum(s.predictor.kappa);
  out << YAML::Key << "root_motion" << YAML::Value << s.predictor.root_motion;
  out << YAML::Key << "root_model" << YAML::Value << s.predictor.root_model;
  out << YAML::Key << "root_acceleration_sd" << YAML::Value
      << YamlNum(s.predictor.root_acceleration_sd);
  out << YAML::Key << "calibration" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (double c : s.predictor.calibration) out << YamlNum(c);
  out << YAML::EndSeq;
  out << YAML::EndMap;

  out << YAML::Key << "sensing" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "latency" << YAML::Value << YamlNum(s.sensing.latency);
  out << YAML::Key << "dropout" << YAML::Value << YamlNum(s.sensing.dropout);
  out << YAML::Key << "position_noise" << YAML::Value << YamlNum(s.sensing.position_noise);
  out << YAML::EndMap;

  const ScenarioVariations& vary = s.vary;
  if (!vary.empty()) {
    auto range = [&](const char* key, const std::optional<DrawRange>& r, double scale) {
      if (!r) return;
      out << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq
          << YamlNum(r->lo * scale) << YamlNum(r->hi * scale) << YAML::EndSeq;
    };
    out << YAML::Key << "vary" << YAML::Value << YAML::BeginMap;
    if (!vary.clips.empty()) {
      out << YAML::Key << "clips" << YAML::Value << YAML::BeginSeq;
      for (const SequenceId& c : vary.clips) {
        out << YAML::Flow << YAML::BeginMap << YAML::Key << "subject" << YAML::Value << c.subject
            << YAML::Key << "action" << YAML::Value << c.action << YAML::Key << "subaction"
            << YAML::Value << c.subaction << YAML::EndMap;
      }
      out << YAML::EndSeq;
    }
    range("start_frame", vary.start_frame, 1.0);
    range("position_x", vary.position_x, 1.0);
    range("position_y", vary.position_y, 1.0);
    range("yaw_deg", vary.yaw, 1.0 / kDegreesToRadians);
    range("speed", vary.speed, 1.0);
    if (vary.mirror) out << YAML::Key << "mirror" << YAML::Value << YamlNum(*vary.mirror);
    range("latency", vary.latency, 1.0);
    range("dropout", vary.dropout, 1.0);
    range("position_noise", vary.position_noise, 1.0);
    out << YAML::EndMap;
  }

  out << YAML::EndMap;
  FORESIGHT_DEMAND(out.good());
  return std::string(out.c_str()) + "\n";
}

}  // namespace foresight::sim
