// Implementation of foresight/predictor/model_file.h.
#include "foresight/predictor/model_file.h"

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string_view>
#include <type_traits>
#include <utility>

#include "foresight/predictor/error.h"
#include "foresight/predictor/file_util.h"
#include "foresight/predictor/root_forecast.h"

namespace foresight {

namespace {

constexpr char kMagic[8] = {'F', 'S', 'G', 'P', 'M', 'D', 'L', '\n'};

using nlohmann::json;

json ConfigToJson(const GpConfig& c) {
  return {{"input_size", c.input_size},
          {"output_size", c.output_size},
          {"num_latents", c.num_latents},
          {"num_inducing", c.num_inducing},
          {"kernel", GpKernelToString(c.kernel)},
          {"linear_term", c.linear_term},
          {"scaled_linear", c.scaled_linear},
          {"shared_inducing", c.shared_inducing},
          {"whitened", c.whitened},
          {"shared_noise", c.shared_noise},
          {"noise_rank", c.noise_rank},
          {"jitter_u", c.jitter_u},
          {"jitter_f", c.jitter_f},
          {"jitter_y", c.jitter_y},
          {"noise_floor", c.noise_floor},
          {"cholesky_retry_jitter", c.cholesky_retry_jitter},
          {"cholesky_max_retries", c.cholesky_max_retries}};
}

json VectorToJson(const Eigen::VectorXd& v) {
  return std::vector<double>(v.data(), v.data() + v.size());
}

// nlohmann converts any number to an integer type with a cast: 1e99 is undefined behaviour, and
// 1.5 or -1 (a seed) silently become 1 and 2^64 - 1. So an integer field must hold an integer
// that fits.
template <typename T>
bool IsIntegerOf(const json& v) {
  if (v.is_number_unsigned()) return std::in_range<T>(v.get<std::uint64_t>());
  if (v.is_number_integer()) return std::in_range<T>(v.get<std::int64_t>());
  return false;
}

// Reads field `key` of object `j` as T, naming the file and the key path on any mismatch.
template <typename T>
T Get(const json& j, const char* key, const std::filesystem::path& path, const std::string& where) {
  const std::string name = where.empty() ? key : where + "." + key;
  if (!j.is_object() || !j.contains(key)) throw InputError(path, 0, "missing field '" + name + "'");
  const json& v = j.at(key);
  bool integers = true;
  if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) integers = IsIntegerOf<T>(v);
  if constexpr (std::is_same_v<T, std::vector<int>>) {
    integers = !v.is_array() || std::all_of(v.begin(), v.end(), IsIntegerOf<int>);
  }
  if (!integers) {
    std::string value = v.dump();
    if (value.size() > 40) value = value.substr(0, 40) + "...";
    throw InputError(path, 0,
                     "field '" + name + "' must hold whole numbers in range, found " + value);
  }
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    throw InputError(
        path, 0,
        "field '" + name + "' has the wrong type (" + std::string(j.at(key).type_name()) + ")");
  }
}

Eigen::VectorXd GetVector(const json& j, const char* key, const std::filesystem::path& path,
                          const std::string& where) {
  const auto v = Get<std::vector<double>>(j, key, path, where);
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

json MatrixToJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) {
    rows.push_back(std::vector<double>(m.cols()));
    for (Eigen::Index c = 0; c < m.cols(); ++c) rows.back()[c] = m(r, c);
  }
  return rows;
}

Eigen::MatrixXd GetMatrix(const json& j, const char* key, const std::filesystem::path& path,
                          const std::string& where) {
  const auto rows = Get<std::vector<std::vector<double>>>(j, key, path, where);
  const Eigen::Index cols = rows.empty() ? 0 : static_cast<Eigen::Index>(rows[0].size());
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows.size()), cols);
  for (std::size_t r = 0; r < rows.size(); ++r) {
    if (static_cast<Eigen::Index>(rows[r].size()) != cols) {
      throw InputError(path, 0,
                       "field '" + where + "." + key + "' row " + std::to_string(r) + " has " +
                           std::to_string(rows[r].size()) + " entries, row 0 has " +
                           std::to_string(cols));
    }
    for (Eigen::Index c = 0; c < cols; ++c) m(static_cast<Eigen::Index>(r), c) = rows[r][c];
  }
  return m;
}

GpConfig ConfigFromJson(const json& j, const std::filesystem::path& path) {
  GpConfig c;
  c.input_size = Get<int>(j, "input_size", path, "config");
  c.output_size = Get<int>(j, "output_size", path, "config");
  c.num_latents = Get<int>(j, "num_latents", path, "config");
  c.num_inducing = Get<int>(j, "num_inducing", path, "config");
  const auto kernel = Get<std::string>(j, "kernel", path, "config");
  if (!StringToGpKernel(kernel, &c.kernel)) {
    throw InputError(path, 0, "config.kernel = '" + kernel + "' is not a known kernel");
  }
  c.linear_term = Get<bool>(j, "linear_term", path, "config");
  c.scaled_linear = Get<bool>(j, "scaled_linear", path, "config");
  c.shared_inducing = Get<bool>(j, "shared_inducing", path, "config");
  c.whitened = Get<bool>(j, "whitened", path, "config");
  // Files before the option have the paper's shared noise.
  if (j.contains("shared_noise")) c.shared_noise = Get<bool>(j, "shared_noise", path, "config");
  // Files before version 6 have diagonal noise.
  if (j.contains("noise_rank")) c.noise_rank = Get<int>(j, "noise_rank", path, "config");
  c.jitter_u = Get<double>(j, "jitter_u", path, "config");
  c.jitter_f = Get<double>(j, "jitter_f", path, "config");
  c.jitter_y = Get<double>(j, "jitter_y", path, "config");
  c.noise_floor = Get<double>(j, "noise_floor", path, "config");
  c.cholesky_retry_jitter = Get<double>(j, "cholesky_retry_jitter", path, "config");
  c.cholesky_max_retries = Get<int>(j, "cholesky_max_retries", path, "config");
  std::string error;
  if (!c.IsValid(&error)) throw InputError(path, 0, "bad configuration: " + error);
  return c;
}

json RootToJson(const RootModel& r) {
  json j = {{"config", ConfigToJson(r.params.config())},
            {"num_past_poses", r.num_past_poses},
            {"pose_dt", r.pose_dt},
            {"input_scale", VectorToJson(r.input_scale)},
            {"output_scale", VectorToJson(r.output_scale)},
            {"velocity_window", r.velocity_window},
            {"noise_a", MatrixToJson(r.noise_a)},
            {"noise_speed", MatrixToJson(r.noise_speed)},
            {"noise_yaw_rate", MatrixToJson(r.noise_yaw_rate)}};
  if (!r.noise_bin_edges.empty()) {
    j["noise_bin_edges"] = r.noise_bin_edges;
    json bins = json::array();
    for (const Eigen::MatrixXd& m : r.noise_bin_a) bins.push_back(MatrixToJson(m));
    j["noise_bin_a"] = bins;
  }
  return j;
}

// Before any parameters are allocated: a corrupt header can declare sizes that would take
// terabytes (or overflow GpLayout's std::int64_t sums), and the count the file holds bounds them.
// The leading terms of GpLayout's size, in double, are a lower bound that cannot overflow.
void CheckSizesFit(const GpConfig& c, int num_groups, std::uint64_t n_params,
                   const std::filesystem::path& path, const std::string& what) {
  const double H = c.input_size, F = c.output_size, L = c.num_latents, M = c.num_inducing;
  const double needed = num_groups * (c.num_inducing_sets() * H * M + L * F + L * M * M);
  if (needed > static_cast<double>(n_params)) {
    char count[32];
    std::snprintf(count, sizeof count, "%.0f", needed);
    throw InputError(path, 0,
                     "wrong sizes: the " + what + " configuration needs at least " + count +
                         " parameters, the file holds " + std::to_string(n_params));
  }
}

// The root's fields; its parameters follow the body's in the file's parameter block.
RootModel RootFromJson(const json& j, const std::filesystem::path& path, std::uint64_t n_params) {
  RootModel r;
  const std::string w = "root";
  const GpConfig config = ConfigFromJson(Get<json>(j, "config", path, w), path);
  CheckSizesFit(config, kNumRootComponents, n_params, path, "root");
  r.params = GpParameters(config, kNumRootComponents);
  r.num_past_poses = Get<int>(j, "num_past_poses", path, w);
  r.pose_dt = Get<double>(j, "pose_dt", path, w);
  const Eigen::VectorXd in = GetVector(j, "input_scale", path, w);
  const Eigen::VectorXd out = GetVector(j, "output_scale", path, w);
  if (in.size() != 3 || out.size() != 3) {
    throw InputError(path, 0, "root.input_scale and root.output_scale must have 3 entries");
  }
  r.input_scale = in;
  r.output_scale = out;
  r.velocity_window = Get<int>(j, "velocity_window", path, w);
  r.noise_a = GetMatrix(j, "noise_a", path, w);
  r.noise_speed = GetMatrix(j, "noise_speed", path, w);
  r.noise_yaw_rate = GetMatrix(j, "noise_yaw_rate", path, w);
  // Optional: files before version 4 have no speed bins.
  if (j.contains("noise_bin_edges")) {
    r.noise_bin_edges = Get<std::vector<double>>(j, "noise_bin_edges", path, w);
    const json bins = Get<json>(j, "noise_bin_a", path, w);
    if (!bins.is_array()) throw InputError(path, 0, "field 'root.noise_bin_a' must be an array");
    for (std::size_t b = 0; b < bins.size(); ++b) {
      const std::string key = "noise_bin_a[" + std::to_string(b) + "]";
      r.noise_bin_a.push_back(GetMatrix(json{{key, bins[b]}}, key.c_str(), path, w));
    }
  }
  return r;
}

json CalibrationToJson(const ModelCalibration& c) {
  json j = {{"feature_scale", c.feature_scale},
            {"position_scale", c.position_scale},
            {"fitted_on", c.fitted_on}};
  if (c.HasActivityBins()) j["activity_edges"] = c.activity_edges;
  if (!c.activity_position_scale.empty()) j["activity_position_scale"] = c.activity_position_scale;
  if (!c.frozen_position_scale.empty()) {
    j["frozen_position_scale"] = c.frozen_position_scale;
    j["frozen_activity_position_scale"] = c.frozen_activity_position_scale;
  }
  auto mixture = [](const ScaleMixture& m) {
    return json{{"weight", m.weight}, {"narrow", m.narrow}, {"wide", m.wide}};
  };
  if (!c.scale_mixture.empty()) j["scale_mixture"] = mixture(c.scale_mixture);
  if (!c.activity_feature_scale.empty()) j["activity_feature_scale"] = c.activity_feature_scale;
  if (!c.activity_scale_mixture.empty()) {
    json bins = json::array();
    for (const ScaleMixture& m : c.activity_scale_mixture) bins.push_back(mixture(m));
    j["activity_scale_mixture"] = bins;
  }
  return j;
}

ModelCalibration CalibrationFromJson(const json& j, const std::filesystem::path& path) {
  ModelCalibration c;
  const std::string w = "calibration";
  c.feature_scale = Get<std::vector<double>>(j, "feature_scale", path, w);
  c.position_scale = Get<std::vector<double>>(j, "position_scale", path, w);
  c.fitted_on = Get<std::string>(j, "fitted_on", path, w);
  // Optional: files written before the activity bins have none; every binned table needs them.
  if (j.contains("activity_edges") || j.contains("activity_position_scale") ||
      j.contains("activity_feature_scale") || j.contains("activity_scale_mixture")) {
    c.activity_edges = Get<std::vector<double>>(j, "activity_edges", path, w);
  }
  if (j.contains("activity_position_scale")) {
    c.activity_position_scale =
        Get<std::vector<std::vector<double>>>(j, "activity_position_scale", path, w);
  }
  // Optional: files before version 3 have none.
  if (j.contains("frozen_position_scale")) {
    c.frozen_position_scale = Get<std::vector<double>>(j, "frozen_position_scale", path, w);
    c.frozen_activity_position_scale =
        Get<std::vector<std::vector<double>>>(j, "frozen_activity_position_scale", path, w);
  }
  auto mixture = [&](const json& m, const std::string& where) {
    if (!m.is_object()) throw InputError(path, 0, "field '" + where + "' must be an object");
    ScaleMixture out;
    out.weight = Get<std::vector<double>>(m, "weight", path, where);
    out.narrow = Get<std::vector<double>>(m, "narrow", path, where);
    out.wide = Get<std::vector<double>>(m, "wide", path, where);
    return out;
  };
  if (j.contains("scale_mixture")) {
    c.scale_mixture = mixture(j["scale_mixture"], "calibration.scale_mixture");
  }
  // Optional: files before version 5 have neither.
  if (j.contains("activity_feature_scale")) {
    c.activity_feature_scale =
        Get<std::vector<std::vector<double>>>(j, "activity_feature_scale", path, w);
  }
  if (j.contains("activity_scale_mixture")) {
    const json& bins = j["activity_scale_mixture"];
    if (!bins.is_array()) {
      throw InputError(path, 0, "field 'calibration.activity_scale_mixture' must be an array");
    }
    for (std::size_t b = 0; b < bins.size(); ++b) {
      c.activity_scale_mixture.push_back(
          mixture(bins[b], "calibration.activity_scale_mixture[" + std::to_string(b) + "]"));
    }
  }
  return c;
}

json ProvenanceToJson(const ModelProvenance& p) {
  return {{"protocol", p.protocol},
          {"training_subjects", p.training_subjects},
          {"training_files", p.training_files},
          {"num_training_windows", p.num_training_windows},
          {"validation", p.validation},
          {"seed", p.seed},
          {"epochs", p.epochs},
          {"best_epoch", p.best_epoch},
          {"best_val_nll", p.best_val_nll},
          {"train_seconds", p.train_seconds},
          {"command", p.command}};
}

ModelProvenance ProvenanceFromJson(const json& j, const std::filesystem::path& path) {
  ModelProvenance p;
  const std::string w = "provenance";
  p.protocol = Get<std::string>(j, "protocol", path, w);
  p.training_subjects = Get<std::vector<std::string>>(j, "training_subjects", path, w);
  p.training_files = Get<std::vector<std::string>>(j, "training_files", path, w);
  p.num_training_windows = Get<long>(j, "num_training_windows", path, w);
  p.validation = Get<std::string>(j, "validation", path, w);
  p.seed = Get<std::uint64_t>(j, "seed", path, w);
  p.epochs = Get<int>(j, "epochs", path, w);
  p.best_epoch = Get<int>(j, "best_epoch", path, w);
  // NaN is written as null by nlohmann::json.
  p.best_val_nll = j.contains("best_val_nll") && j["best_val_nll"].is_null()
                       ? std::numeric_limits<double>::quiet_NaN()
                       : Get<double>(j, "best_val_nll", path, w);
  p.train_seconds = Get<double>(j, "train_seconds", path, w);
  p.command = Get<std::string>(j, "command", path, w);
  return p;
}

template <typename T>
void Append(std::string* out, const T& value) {
  out->append(reinterpret_cast<const char*>(&value), sizeof(T));
}

// A cursor over the file's bytes that names the file when it runs out.
class Reader {
 public:
  Reader(std::string_view bytes, const std::filesystem::path& path) : bytes_(bytes), path_(path) {}
  template <typename T>
  T Read(const char* what) {
    T value;
    std::memcpy(&value, Take(sizeof(T), what).data(), sizeof(T));
    return value;
  }
  std::string_view Take(std::size_t n, const char* what) {
    if (n > bytes_.size() - pos_) {
      throw InputError(path_, 0,
                       "truncated: " + std::string(what) + " needs " + std::to_string(n) +
                           " bytes at offset " + std::to_string(pos_) + ", the file has " +
                           std::to_string(bytes_.size() - pos_) + " left");
    }
    const auto out = bytes_.substr(pos_, n);
    pos_ += n;
    return out;
  }
  std::size_t position() const { return pos_; }
  std::size_t remaining() const { return bytes_.size() - pos_; }

 private:
  std::string_view bytes_;
  const std::filesystem::path& path_;
  std::size_t pos_ = 0;
};

std::uint32_t Crc32(std::string_view bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes uInt lengths; feed large buffers in pieces.
  std::size_t pos = 0;
  while (pos < bytes.size()) {
    const std::size_t n = std::min<std::size_t>(bytes.size() - pos, 1u << 30);
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + pos), static_cast<uInt>(n));
    pos += n;
  }
  return static_cast<std::uint32_t>(crc);
}

}  // namespace

int ModelCalibration::ActivityBin(double activity) const {
  if (!HasActivityBins() || !std::isfinite(activity)) return -1;
  return static_cast<int>(std::upper_bound(activity_edges.begin(), activity_edges.end(), activity) -
                          activity_edges.begin());
}

std::span<const double> ModelCalibration::PositionScale(double activity) const {
  const int bin = activity_position_scale.empty() ? -1 : ActivityBin(activity);
  return bin < 0 ? std::span<const double>(position_scale)
                 : std::span<const double>(activity_position_scale[bin]);
}

std::span<const double> ModelCalibration::FeatureScale(double activity) const {
  const int bin = activity_feature_scale.empty() ? -1 : ActivityBin(activity);
  return bin < 0 ? std::span<const double>(feature_scale)
                 : std::span<const double>(activity_feature_scale[bin]);
}

const ScaleMixture& ModelCalibration::Mixture(double activity) const {
  const int bin = activity_scale_mixture.empty() ? -1 : ActivityBin(activity);
  return bin < 0 ? scale_mixture : activity_scale_mixture[bin];
}

std::span<const double> ModelCalibration::PositionScale(double activity, bool frozen_root) const {
  if (!frozen_root || frozen_position_scale.empty()) return PositionScale(activity);
  const int bin = ActivityBin(activity);
  return bin < 0 || frozen_activity_position_scale.empty()
             ? std::span<const double>(frozen_position_scale)
             : std::span<const double>(frozen_activity_position_scale[bin]);
}

bool PredictorModel::IsValid(std::string* error) const {
  std::string e;
  const GpConfig& c = params.config();
  if (!c.IsValid(&e)) {
  } else if (params.num_groups() != norm.num_groups()) {
    e = "PredictorModel: " + std::to_string(params.num_groups()) + " GP groups but " +
        std::to_string(norm.num_groups()) + " active features";
  } else if (c.input_size != window.num_input_frames || c.output_size != window.num_output_frames) {
    e = "PredictorModel: GP sizes H = " + std::to_string(c.input_size) +
        ", F = " + std::to_string(c.output_size) +
        " differ from the window's H = " + std::to_string(window.num_input_frames) +
        ", F = " + std::to_string(window.num_output_frames);
  } else if (!norm.IsValid(&e)) {
  } else if (root.has_value() && !root->IsValid(&e)) {
  } else if (root.has_value() && root->params.config().output_size != c.output_size) {
    e = "PredictorModel: the root model forecasts " +
        std::to_string(root->params.config().output_size) + " steps, the body " +
        std::to_string(c.output_size);
  }
  auto scale_ok = [&](const std::vector<double>& v, const char* name) {
    if (!e.empty()) return;
    if (!v.empty() && static_cast<int>(v.size()) != c.output_size) {
      e = std::string("PredictorModel: calibration.") + name + " has " + std::to_string(v.size()) +
          " values; must be 0 or F = " + std::to_string(c.output_size);
    }
    for (double x : v) {
      if (e.empty() && !(x > 0.0 && std::isfinite(x))) {
        e = std::string("PredictorModel: calibration.") + name + " holds " + std::to_string(x) +
            "; every factor must be finite and > 0";
      }
    }
  };
  scale_ok(calibration.feature_scale, "feature_scale");
  scale_ok(calibration.position_scale, "position_scale");
  auto mixture_ok = [&](const ScaleMixture& mix, const std::string& name) {
    if (!e.empty() || mix.empty()) return;
    scale_ok(mix.narrow, (name + ".narrow").c_str());
    scale_ok(mix.wide, (name + ".wide").c_str());
    if (e.empty() &&
        (mix.weight.size() != static_cast<std::size_t>(c.output_size) ||
         mix.narrow.size() != mix.weight.size() || mix.wide.size() != mix.weight.size())) {
      e = "PredictorModel: calibration." + name + " needs F = " + std::to_string(c.output_size) +
          " values in weight, narrow and wide, has " + std::to_string(mix.weight.size()) + ", " +
          std::to_string(mix.narrow.size()) + ", " + std::to_string(mix.wide.size());
    }
    for (std::size_t k = 0; e.empty() && k < mix.weight.size(); ++k) {
      if (!(mix.weight[k] >= 0.0 && mix.weight[k] <= 1.0)) {
        e = "PredictorModel: calibration." + name + ".weight[" + std::to_string(k) +
            "] = " + std::to_string(mix.weight[k]) + "; must be in [0, 1]";
      }
    }
  };
  mixture_ok(calibration.scale_mixture, "scale_mixture");
  const auto& edges = calibration.activity_edges;
  const auto& bins = calibration.activity_position_scale;
  if (e.empty() && !bins.empty() && edges.size() + 1 != bins.size()) {
    e = "PredictorModel: calibration has " + std::to_string(bins.size()) + " activity bins but " +
        std::to_string(edges.size()) + " activity_edges; must be one fewer edge than bins";
  }
  const auto& feature_bins = calibration.activity_feature_scale;
  const auto& mixture_bins = calibration.activity_scale_mixture;
  auto bins_match_edges = [&](std::size_t n, const char* name) {
    if (e.empty() && n > 0 && edges.size() + 1 != n) {
      e = "PredictorModel: calibration has " + std::to_string(n) + " " + name + " bins for " +
          std::to_string(edges.size()) + " activity_edges";
    }
  };
  bins_match_edges(feature_bins.size(), "activity_feature_scale");
  bins_match_edges(mixture_bins.size(), "activity_scale_mixture");
  if (e.empty() && !calibration.HasActivityBins() && !edges.empty()) {
    e = "PredictorModel: calibration.activity_edges without activity_position_scale";
  }
  for (std::size_t b = 0; e.empty() && b < feature_bins.size(); ++b) {
    const std::string name = "activity_feature_scale[" + std::to_string(b) + "]";
    if (feature_bins[b].empty()) e = "PredictorModel: calibration." + name + " is empty";
    scale_ok(feature_bins[b], name.c_str());
  }
  for (std::size_t b = 0; b < mixture_bins.size(); ++b) {
    mixture_ok(mixture_bins[b], "activity_scale_mixture[" + std::to_string(b) + "]");
  }
  for (std::size_t i = 0; e.empty() && i < edges.size(); ++i) {
    if (!std::isfinite(edges[i]) || (i > 0 && !(edges[i] > edges[i - 1]))) {
      e = "PredictorModel: calibration.activity_edges must be finite and increasing (edge " +
          std::to_string(i) + " = " + std::to_string(edges[i]) + ")";
    }
  }
  for (std::size_t b = 0; e.empty() && b < bins.size(); ++b) {
    const std::string name = "activity_position_scale[" + std::to_string(b) + "]";
    if (bins[b].empty()) e = "PredictorModel: calibration." + name + " is empty";
    scale_ok(bins[b], name.c_str());
  }
  scale_ok(calibration.frozen_position_scale, "frozen_position_scale");
  const auto& frozen_bins = calibration.frozen_activity_position_scale;
  if (e.empty() && !frozen_bins.empty() &&
      (frozen_bins.size() != bins.size() || calibration.frozen_position_scale.empty())) {
    e = "PredictorModel: calibration has " + std::to_string(frozen_bins.size()) +
        " frozen_activity_position_scale bins for " + std::to_string(bins.size()) +
        " activity bins" + (calibration.frozen_position_scale.empty() ? " and no pooled ones" : "");
  }
  for (std::size_t b = 0; e.empty() && b < frozen_bins.size(); ++b) {
    const std::string name = "frozen_activity_position_scale[" + std::to_string(b) + "]";
    if (frozen_bins[b].empty()) e = "PredictorModel: calibration." + name + " is empty";
    scale_ok(frozen_bins[b], name.c_str());
  }
  if (error != nullptr) *error = e;
  return e.empty();
}

void SavePredictorModel(const PredictorModel& model, const std::filesystem::path& path) {
  std::string error;
  FORESIGHT_THROW_UNLESS(model.IsValid(&error), error);
  json header = {
      {"format", "foresight GP motion predictor"},
      {"format_version", kModelFormatVersion},
      {"config", ConfigToJson(model.params.config())},
      {"num_groups", model.params.num_groups()},
      {"representation", RepresentationToString(model.norm.representation)},
      {"window",
       {{"num_input_frames", model.window.num_input_frames},
        {"num_output_frames", model.window.num_output_frames},
        {"stride", model.window.stride}}},
      {"active", model.norm.active},
      {"norm_mean", VectorToJson(model.norm.mean)},
      {"norm_std", VectorToJson(model.norm.std)},
      {"feature_mean", VectorToJson(model.norm.feature_mean)},
      {"provenance", ProvenanceToJson(model.provenance)},
      {"calibration", CalibrationToJson(model.calibration)},
  };
  if (model.root.has_value()) header["root"] = RootToJson(*model.root);
  const std::string text = header.dump(1);
  Eigen::VectorXd data = model.params.data();
  if (model.root.has_value()) {
    const Eigen::VectorXd& r = model.root->params.data();
    data.conservativeResize(data.size() + r.size());
    data.tail(r.size()) = r;
  }
  std::string bytes;
  bytes.reserve(64 + text.size() + sizeof(double) * static_cast<std::size_t>(data.size()));
  bytes.append(kMagic, sizeof(kMagic));
  Append(&bytes, kModelFormatVersion);
  Append(&bytes, static_cast<std::uint64_t>(text.size()));
  bytes.append(text);
  Append(&bytes, static_cast<std::uint64_t>(data.size()));
  bytes.append(reinterpret_cast<const char*>(data.data()), sizeof(double) * data.size());
  Append(&bytes, Crc32(bytes));
  WriteFileAtomically(path, bytes);
}

PredictorModel LoadPredictorModel(const std::filesystem::path& path) {
  const std::string bytes = ReadFile(path);
  Reader in(bytes, path);
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    throw InputError(path, 0, "not a foresight model file (bad magic bytes)");
  }
  in.Take(sizeof(kMagic), "magic");
  const auto version = in.Read<std::uint32_t>("format version");
  if (version < kOldestModelFormatVersion || version > kModelFormatVersion) {
    throw InputError(path, 0,
                     "unsupported format version " + std::to_string(version) +
                         " (this build reads versions " +
                         std::to_string(kOldestModelFormatVersion) + " to " +
                         std::to_string(kModelFormatVersion) + ")");
  }
  const auto n_json = in.Read<std::uint64_t>("header length");
  const std::string_view text = in.Take(n_json, "JSON header");
  const auto n_params = in.Read<std::uint64_t>("parameter count");
  if (n_params > in.remaining() / sizeof(double)) {
    throw InputError(path, 0,
                     "truncated: " + std::to_string(n_params) +
                         " parameters declared, the file holds at most " +
                         std::to_string(in.remaining() / sizeof(double)));
  }
  const std::string_view param_bytes = in.Take(n_params * sizeof(double), "parameters");
  const std::size_t checked = in.position();
  const auto stored_crc = in.Read<std::uint32_t>("checksum");
  if (in.remaining() != 0) {
    throw InputError(path, 0,
                     std::to_string(in.remaining()) + " unexpected bytes after the checksum");
  }
  const std::uint32_t crc = Crc32(std::string_view(bytes).substr(0, checked));
  if (crc != stored_crc) {
    throw InputError(path, 0,
                     "checksum mismatch (stored " + std::to_string(stored_crc) + ", computed " +
                         std::to_string(crc) + "): the file is corrupt");
  }

  json header;
  try {
    // A header is 4 levels deep. Copying a json (Get<json>) recurses once per level, so a corrupt
    // header nested 100 000 deep would overflow the stack: refuse it while parsing.
    constexpr int kMaxHeaderDepth = 64;
    header = json::parse(text, [&path](int depth, json::parse_event_t, json&) {
      if (depth > kMaxHeaderDepth) {
        throw InputError(
            path, 0,
            "bad JSON header: nested deeper than " + std::to_string(kMaxHeaderDepth) + " levels");
      }
      return true;
    });
  } catch (const json::exception& e) {
    throw InputError(path, 0, std::string("bad JSON header: ") + e.what());
  }
  PredictorModel model;
  const GpConfig config = ConfigFromJson(Get<json>(header, "config", path, ""), path);
  const int num_groups = Get<int>(header, "num_groups", path, "");
  if (num_groups < 0) throw InputError(path, 0, "num_groups = " + std::to_string(num_groups));
  CheckSizesFit(config, num_groups, n_params, path, "body");
  model.params = GpParameters(config, num_groups);
  if (version >= 2 && header.contains("root")) {
    model.root = RootFromJson(header["root"], path, n_params);
  }
  const std::uint64_t body_params = model.params.data().size();
  const std::uint64_t root_params = model.root ? model.root->params.data().size() : 0;
  if (body_params + root_params != n_params) {
    throw InputError(path, 0,
                     "wrong sizes: the configuration needs " +
                         std::to_string(body_params + root_params) +
                         " parameters, the file holds " + std::to_string(n_params));
  }
  std::memcpy(model.params.data().data(), param_bytes.data(), body_params * sizeof(double));
  if (model.root) {
    std::memcpy(model.root->params.data().data(), param_bytes.data() + body_params * sizeof(double),
                root_params * sizeof(double));
  }
  if (version >= 2) {
    model.calibration = CalibrationFromJson(Get<json>(header, "calibration", path, ""), path);
  }

  const auto representation = Get<std::string>(header, "representation", path, "");
  try {
    model.norm.representation = StringToRepresentation(representation);
  } catch (const InputError& e) {
    throw InputError(path, 0, std::string("field 'representation': ") + e.what());
  }
  model.norm.active = Get<std::vector<int>>(header, "active", path, "");
  model.norm.mean = GetVector(header, "norm_mean", path, "");
  model.norm.std = GetVector(header, "norm_std", path, "");
  model.norm.feature_mean = GetVector(header, "feature_mean", path, "");
  const json& window = Get<json>(header, "window", path, "");
  model.window.num_input_frames = Get<int>(window, "num_input_frames", path, "window");
  model.window.num_output_frames = Get<int>(window, "num_output_frames", path, "window");
  model.window.stride = Get<int>(window, "stride", path, "window");
  model.provenance = ProvenanceFromJson(Get<json>(header, "provenance", path, ""), path);
  if (model.norm.num_features() != NumFeatures(model.norm.representation)) {
    throw InputError(path, 0,
                     "wrong sizes: feature_mean has " + std::to_string(model.norm.num_features()) +
                         " entries, " + RepresentationToString(model.norm.representation) +
                         " needs " + std::to_string(NumFeatures(model.norm.representation)));
  }
  std::string error;
  if (!model.IsValid(&error)) throw InputError(path, 0, "wrong sizes: " + error);
  if (!model.params.data().allFinite() || (model.root && !model.root->params.data().allFinite())) {
    throw InputError(path, 0, "parameters hold NaN or Inf");
  }
  return model;
}

}  // namespace foresight
