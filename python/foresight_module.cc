// The `foresight` Python module: the C++ API of `foresight predict`, `info --model`, `validate`
// and `run` with NumPy arrays (README "Python").
//
//   import foresight
//   p = foresight.Predictor()                          # models/p1_6d.fsgp
//   a = foresight.downsample_to_25hz(foresight.read_motion("S9", "walking", 1))  # (T, 99)
//   f = p.forecast(a[100 - p.num_input_frames + 1 : 101])   # the window ending at frame 100
//   occ = p.occupancy(f, a[100], samples=500, seed=0)       # occ.mean_p_HJ: (F+1, 32, 3) [m]
//
// Arrays: an (H x 99) C-ordered NumPy array of archive frames is, byte for byte, the 99 x H
// column-major matrix the C++ API takes, and a 99 x T result is a (T x 99) array, so archive
// data crosses without copies (non-contiguous or non-float64 input is converted once). Results
// are computed into C++ buffers with the GIL released and handed to NumPy without a copy (the
// array owns the buffer through a capsule); only the per-step matrices of an Occupancy or of
// samples are packed once into one array. Forecast's matrices are read-only views.
//
// Errors: foresight::InputError (bad archive, scenario or model file; its message starts with
// "path:line:") becomes foresight.InputError, a ValueError with .path, .line and .problem;
// std::invalid_argument (a broken contract, e.g. a wrong shape) ValueError; others RuntimeError.
#include <dlfcn.h>
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>
#include <signal.h>

#include <Eigen/Core>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "foresight/predictor/allocator.h"
#include "foresight/predictor/dataset.h"
#include "foresight/predictor/error.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/kinematics.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/model_info.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/rotation.h"
#include "foresight/predictor/skeleton.h"
#include "foresight/sim/controller.h"
#include "foresight/sim/prediction.h"
#include "foresight/sim/run.h"
#include "foresight/sim/run_report.h"
#include "foresight/sim/scenario.h"
#include "foresight/sim/share_dir.h"

namespace py = pybind11;
using namespace pybind11::literals;

namespace foresight::python {

namespace {

namespace fs = std::filesystem;
using Array = py::array_t<double>;
/// Input arrays: converted (copied) only if not already C-ordered float64.
using InputArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// ---------------------------------------------------------------------------------------------
// NumPy arrays and dicts

/// A NumPy array over buffer's memory that owns the buffer (moved, not copied): C order unless
/// strides [bytes] are given. Buffer: std::vector<double> or an Eigen matrix. Needs the GIL.
template <class Buffer>
Array OwningArray(Buffer&& buffer, std::vector<py::ssize_t> shape,
                  std::vector<py::ssize_t> strides = {}) {
  auto* owner = new Buffer(std::forward<Buffer>(buffer));
  const py::capsule capsule(owner, [](void* p) { delete static_cast<Buffer*>(p); });
  if (strides.empty()) return Array(std::move(shape), owner->data(), capsule);
  return Array(std::move(shape), std::move(strides), owner->data(), capsule);
}

/// A JSON value as Python objects. Non-finite numbers become None, as nlohmann's dump writes
/// them, so that a summary equals its summary.json as json.load reads it.
py::object ToPython(const nlohmann::json& j) {
  using Type = nlohmann::json::value_t;
  switch (j.type()) {
    case Type::null:
    case Type::discarded:
      return py::none();
    case Type::boolean:
      return py::bool_(j.get<bool>());
    case Type::number_integer:
      return py::int_(j.get<std::int64_t>());
    case Type::number_unsigned:
      return py::int_(j.get<std::uint64_t>());
    case Type::number_float: {
      const double x = j.get<double>();
      return std::isfinite(x) ? py::object(py::float_(x)) : py::object(py::none());
    }
    case Type::string:
      return py::str(j.get_ref<const std::string&>());
    case Type::binary: {
      const auto& b = j.get_binary();
      return py::bytes(reinterpret_cast<const char*>(b.data()), b.size());
    }
    case Type::array: {
      py::list list;
      for (const nlohmann::json& e : j) list.append(ToPython(e));
      return list;
    }
    case Type::object: {
      py::dict dict;
      for (const auto& [key, value] : j.items()) dict[py::str(key)] = ToPython(value);
      return dict;
    }
  }
  return py::none();
}

std::string ShapeString(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

/// The (rows x 99) array of archive frames as the 99 x rows matrix the C++ API takes, no copy.
/// @throws py::value_error naming what was expected
Eigen::Map<const Eigen::MatrixXd> ArchiveFrames(const InputArray& a, const char* what,
                                                int rows = -1) {
  if (a.ndim() != 2 || a.shape(1) != kArchiveValuesPerFrame || (rows >= 0 && a.shape(0) != rows)) {
    throw py::value_error(std::string(what) + ": expected an array of shape (" +
                          (rows >= 0 ? std::to_string(rows) : std::string("T")) + ", " +
                          std::to_string(kArchiveValuesPerFrame) +
                          ") (one archive frame per row), got shape " + ShapeString(a));
  }
  return {a.data(), kArchiveValuesPerFrame, static_cast<Eigen::Index>(a.shape(0))};
}

/// The (99,) array of one archive frame, no copy.
Eigen::Map<const Eigen::VectorXd> ArchiveFrame(const InputArray& a, const char* what) {
  if (a.ndim() != 1 || a.shape(0) != kArchiveValuesPerFrame) {
    throw py::value_error(std::string(what) + ": expected an array of shape (" +
                          std::to_string(kArchiveValuesPerFrame) +
                          ",) (one archive frame), got shape " + ShapeString(a));
  }
  return {a.data(), kArchiveValuesPerFrame};
}

/// A (T x 99) NumPy array owning the 99 x T matrix of archive values.
Array ArchiveArray(Eigen::MatrixXd values) {
  const py::ssize_t num_frames = values.cols();
  return OwningArray(std::move(values), {num_frames, kArchiveValuesPerFrame});
}

// ---------------------------------------------------------------------------------------------
// Errors

PyObject* g_input_error = nullptr;  // foresight.InputError; one reference held for good

void RegisterInputError(py::module_& m) {
  g_input_error = PyErr_NewExceptionWithDoc(
      "foresight.InputError",
      "Bad input (an archive, scenario or model file, an argument): str() is the message the "
      "foresight program prints, 'path:line: problem'; .path, .line (0: the whole file) and "
      ".problem are its parts.",
      PyExc_ValueError, nullptr);
  if (g_input_error == nullptr) throw py::error_already_set();
  m.attr("InputError") = py::handle(g_input_error);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      const py::object error = py::handle(g_input_error)(e.what());
      error.attr("path") = e.path();
      error.attr("line") = e.line();
      error.attr("problem") = e.problem();
      PyErr_SetObject(g_input_error, error.ptr());
    }
  });
}

// ---------------------------------------------------------------------------------------------
// The predictor

/// A loaded model and the path it came from.
struct Predictor {
  std::shared_ptr<const MotionPredictor> predictor;
  fs::path path;

  const MotionPredictor& get() const { return *predictor; }
};

Predictor LoadPredictor(const std::optional<fs::path>& model) {
  const fs::path path = model.has_value() ? *model : sim::DefaultModelPath();
  py::gil_scoped_release nogil;
  return {std::make_shared<const MotionPredictor>(LoadPredictorModel(path)), path};
}

SamplingOptions MakeSamplingOptions(int num_samples, const std::string& sampling,
                                    std::uint64_t seed) {
  const SamplingOptions options{num_samples, StringToSamplingMode(sampling), seed};
  std::string error;
  if (!options.IsValid(&error)) throw py::value_error(error);
  return options;
}

/// An Occupancy as arrays: step k = 0 the observed pose, joints in H3.6M order.
struct OccupancyArrays {
  double dt = 0.0;
  Array mean_p_HJ;   ///< (F+1, 32, 3) [m]
  Array sigma_p_HJ;  ///< (F+1, 32, 3) per-axis standard deviations [m]
  Array cov_p_HJ;    ///< (F+1, 32, 3, 3) [m^2]
  Array radius95;    ///< (F+1, 32) Occupancy::CalcRadius95 with kappa [m]
};

/// Packs occupancy into one buffer per field (without the GIL), then hands them to NumPy.
OccupancyArrays ToArrays(const Occupancy& occupancy, double kappa) {
  const int K = occupancy.num_steps() + 1;
  std::vector<double> mean(K * kNumJoints * 3), sigma(K * kNumJoints * 3), cov(K * kNumJoints * 9),
      radius(K * kNumJoints);
  {
    py::gil_scoped_release nogil;
    for (int k = 0; k < K; ++k) {
      // A 3 x 32 column-major matrix is the (32, 3) C-ordered block of step k.
      std::memcpy(&mean[k * kNumJoints * 3], occupancy.mean_p_HJ[k].data(),
                  sizeof(double) * kNumJoints * 3);
      std::memcpy(&sigma[k * kNumJoints * 3], occupancy.sigma_p_HJ[k].data(),
                  sizeof(double) * kNumJoints * 3);
      for (int j = 0; j < kNumJoints; ++j) {
        for (int r = 0; r < 3; ++r) {
          for (int c = 0; c < 3; ++c) {
            cov[((k * kNumJoints + j) * 3 + r) * 3 + c] = occupancy.cov_p_HJ[k][j](r, c);
          }
        }
        radius[k * kNumJoints + j] = occupancy.CalcRadius95(k, j, kappa);
      }
    }
  }
  return {occupancy.dt, OwningArray(std::move(mean), {K, kNumJoints, 3}),
          OwningArray(std::move(sigma), {K, kNumJoints, 3}),
          OwningArray(std::move(cov), {K, kNumJoints, 3, 3}),
          OwningArray(std::move(radius), {K, kNumJoints})};
}

/// Sampled positions (N) x (F) x (3 x 32) as one (N, F, 32, 3) array.
Array ToArray(const PositionTrajectories& trajectories, int num_steps) {
  const int N = trajectories.num_samples();
  std::vector<double> out(static_cast<std::size_t>(N) * num_steps * kNumJoints * 3);
  {
    py::gil_scoped_release nogil;
    for (int n = 0; n < N; ++n) {
      for (int t = 0; t < num_steps; ++t) {
        std::memcpy(&out[(static_cast<std::size_t>(n) * num_steps + t) * kNumJoints * 3],
                    trajectories.p_HJ[n][t].data(), sizeof(double) * kNumJoints * 3);
      }
    }
  }
  return OwningArray(std::move(out), {N, num_steps, kNumJoints, 3});
}

void BindPredictor(py::module_& m) {
  py::class_<Forecast>(m, "Forecast",
                       "The forecast of one window, per group g (active feature), in the "
                       "representation's units: y_g ~ N(mean[:, g], psi_g psi_g^T + "
                       "diag(noise_var[:, g])). Its arrays are read-only views.")
      .def_readonly("num_groups", &Forecast::num_groups)
      .def_readonly("num_steps", &Forecast::num_steps, "F")
      .def_readonly("num_factors", &Forecast::num_factors,
                    "K: psi's columns per group (the latents L, then the noise rank r)")
      .def_readonly("mean", &Forecast::mean, "(F, G) predictive mean")
      .def_readonly("psi", &Forecast::psi, "(F, K G) group g's low-rank factor in [gK, gK + K)")
      .def_readonly("noise_var", &Forecast::noise_var, "(F, G) the diagonal part")
      .def(
          "covariance",
          [](const Forecast& f, int g) {
            Eigen::MatrixXd cov;
            {
              py::gil_scoped_release nogil;
              cov = f.CalcCovariance(g);
            }
            return cov;  // pybind11/eigen.h moves it into the array, no copy
          },
          "g"_a, "(F, F) full covariance of group g")
      .def(
          "covariances",
          [](const Forecast& f) {
            const int G = f.num_groups, F = f.num_steps;
            std::vector<double> out(static_cast<std::size_t>(G) * F * F);
            {
              py::gil_scoped_release nogil;
              for (int g = 0; g < G; ++g) {
                // Symmetric, so its column-major storage is also the C-ordered (F, F) block.
                const Eigen::MatrixXd cov = f.CalcCovariance(g);
                std::memcpy(&out[static_cast<std::size_t>(g) * F * F], cov.data(),
                            sizeof(double) * F * F);
              }
            }
            return OwningArray(std::move(out), {G, F, F});
          },
          "(G, F, F) the full covariance of every group")
      .def(
          "marginal_variance",
          [](const Forecast& f) {
            Eigen::MatrixXd var;
            {
              py::gil_scoped_release nogil;
              var = f.CalcMarginalVariance();
            }
            return var;
          },
          "(F, G) per-step marginal variances");

  py::class_<OccupancyArrays>(m, "Occupancy",
                              "Per joint and step, where the person will be: positions p_HJ of "
                              "the 32 H3.6M joints in the root frame H (archive axes, +y up) "
                              "[m]. Step 0 is the observed pose, steps 1..F are dt apart.")
      .def_readonly("dt", &OccupancyArrays::dt, "step period [s]")
      .def_readonly("mean_p_HJ", &OccupancyArrays::mean_p_HJ, "(F+1, 32, 3) mean positions [m]")
      .def_readonly("sigma_p_HJ", &OccupancyArrays::sigma_p_HJ,
                    "(F+1, 32, 3) per-axis standard deviations [m]")
      .def_readonly("cov_p_HJ", &OccupancyArrays::cov_p_HJ, "(F+1, 32, 3, 3) covariances [m^2]")
      .def_readonly("radius95", &OccupancyArrays::radius95,
                    "(F+1, 32) radius of each 95 % sphere, kappa max_i sigma_i [m]")
      .def_property_readonly(
          "num_steps", [](const OccupancyArrays& o) { return o.mean_p_HJ.shape(0) - 1; }, "F");

  py::class_<Predictor>(m, "Predictor",
                        "A trained predictor model file, loaded (foresight/predictor/forecast.h: "
                        "MotionPredictor). Thread-safe; every long call releases the GIL.")
      .def(py::init(&LoadPredictor), "model"_a = py::none(),
           "Loads a model file (default: the shipped models/p1_6d.fsgp, default_model_path()). "
           "Raises InputError naming the file if it is missing or corrupt.")
      .def("__repr__",
           [](const Predictor& p) {
             return "<foresight.Predictor " + p.path.string() + ": H " +
                    std::to_string(p.get().num_input_frames()) + ", F " +
                    std::to_string(p.get().num_output_frames()) + ", " +
                    std::to_string(p.get().num_groups()) + " groups>";
           })
      .def_property_readonly("path", [](const Predictor& p) { return p.path; })
      .def_property_readonly(
          "num_input_frames", [](const Predictor& p) { return p.get().num_input_frames(); }, "H")
      .def_property_readonly(
          "num_output_frames", [](const Predictor& p) { return p.get().num_output_frames(); }, "F")
      .def_property_readonly("num_groups", [](const Predictor& p) { return p.get().num_groups(); })
      .def_property_readonly("num_features",
                             [](const Predictor& p) { return p.get().model().norm.num_features(); })
      .def_property_readonly("representation",
                             [](const Predictor& p) {
                               return RepresentationToString(p.get().model().norm.representation);
                             })
      .def(
          "info",
          [](const Predictor& p) {
            return ToPython(MakeModelInfoJson(p.get().model(), p.path.string()));
          },
          "The model as a dict: what `foresight info --model FILE --json` prints.")
      .def(
          "forecast",
          [](const Predictor& p, const InputArray& past) {
            const auto values = ArchiveFrames(past, "past", p.get().num_input_frames());
            py::gil_scoped_release nogil;
            return p.get().CalcForecast(values);
          },
          "past"_a,
          "The forecast from the last H archive frames at 25 Hz, oldest first: an (H, 99) "
          "array (rows of read_archive / read_motion, downsampled).")
      .def(
          "occupancy",
          [](const Predictor& p, const Forecast& f, const InputArray& last, int samples,
             const std::string& sampling, std::uint64_t seed, double kappa) {
            const auto last_values = ArchiveFrame(last, "last");
            const SamplingOptions options = MakeSamplingOptions(samples, sampling, seed);
            Occupancy occupancy;
            {
              py::gil_scoped_release nogil;
              occupancy = p.get().CalcOccupancy(f, last_values, options);
            }
            return ToArrays(occupancy, kappa);
          },
          "forecast"_a, "last"_a, "samples"_a = 200, "sampling"_a = "coherent", "seed"_a = 0,
          "kappa"_a = 2.80,
          "Mean and covariance of `samples` sampled futures per joint and step (what `foresight "
          "predict` reports with --stat-samples); step 0 is the FK of `last`, the last observed "
          "archive frame (99,). sampling: 'coherent' or 'independent'.")
      .def(
          "occupancy_linearized",
          [](const Predictor& p, const Forecast& f, const InputArray& last, double kappa) {
            const auto last_values = ArchiveFrame(last, "last");
            Occupancy occupancy;
            {
              py::gil_scoped_release nogil;
              occupancy = p.get().CalcOccupancyLinearized(f, last_values);
            }
            return ToArrays(occupancy, kappa);
          },
          "forecast"_a, "last"_a, "kappa"_a = 2.80,
          "The occupancy without samples, FK linearised about the forecast mean (the "
          "simulation's default).")
      .def(
          "sample_positions",
          [](const Predictor& p, const Forecast& f, int samples, const std::string& sampling,
             std::uint64_t seed) {
            const SamplingOptions options = MakeSamplingOptions(samples, sampling, seed);
            PositionTrajectories trajectories;
            {
              py::gil_scoped_release nogil;
              trajectories = p.get().SamplePositions(f, options);
            }
            return ToArray(trajectories, f.num_steps);
          },
          "forecast"_a, "samples"_a, "sampling"_a = "coherent", "seed"_a = 0,
          "(N, F, 32, 3) joint positions p_HJ [m] of N sampled futures, steps 1..F (`foresight "
          "predict --samples N --seed S`).")
      .def(
          "sample_features",
          [](const Predictor& p, const Forecast& f, int samples, const std::string& sampling,
             std::uint64_t seed) {
            const SamplingOptions options = MakeSamplingOptions(samples, sampling, seed);
            std::vector<double> out;
            int D = 0;
            {
              py::gil_scoped_release nogil;
              const std::vector<Eigen::MatrixXd> draws = p.get().SampleFeatures(f, options);
              D = p.get().model().norm.num_features();
              out.resize(static_cast<std::size_t>(samples) * f.num_steps * D);
              // A D x F column-major draw is the C-ordered (F, D) block of its sample.
              for (int n = 0; n < samples; ++n) {
                std::memcpy(&out[static_cast<std::size_t>(n) * f.num_steps * D], draws[n].data(),
                            sizeof(double) * f.num_steps * D);
              }
            }
            return OwningArray(std::move(out), {samples, f.num_steps, D});
          },
          "forecast"_a, "samples"_a, "sampling"_a = "coherent", "seed"_a = 0,
          "(N, F, D) sampled feature trajectories, pruned features at their constants.");
}

// ---------------------------------------------------------------------------------------------
// The archive

void BindArchive(py::module_& m) {
  m.def(
      "read_archive",
      [](const fs::path& path) {
        Eigen::MatrixXd values;
        {
          py::gil_scoped_release nogil;
          values = ReadArchiveFile(path);
        }
        return ArchiveArray(std::move(values));
      },
      "path"_a,
      "Reads a .txt or .txt.gz archive file into a (T, 99) array, one 50 Hz frame per row. "
      "Raises InputError naming the file and line as the program does, e.g. "
      "'S1/walking_1.txt:12: expected 99 values, found 98'.");
  m.def(
      "parse_archive_text",
      [](const std::string& text, const fs::path& path_for_errors) {
        Eigen::MatrixXd values;
        {
          py::gil_scoped_release nogil;
          values = ParseArchiveText(text, path_for_errors);
        }
        return ArchiveArray(std::move(values));
      },
      "text"_a, "path_for_errors"_a = "<text>",
      "Parses archive text (99 comma-separated decimals per line, every line ending in a "
      "newline) into a (T, 99) array; errors name path_for_errors and the line.");
  m.def(
      "read_motion",
      [](const std::string& subject, const std::string& action, int subaction,
         const std::string& data) {
        Motion motion;
        {
          py::gil_scoped_release nogil;
          motion = ReadMotion(ResolveDataRoot(data), SequenceId{subject, action, subaction});
        }
        return ArchiveArray(std::move(motion.values));
      },
      "subject"_a, "action"_a, "subaction"_a = 1, "data"_a = "",
      "One recording of the archive as a (T, 99) array at 50 Hz. data: the dataset root (default: "
      "$H36M_DIR, else ../shared/data/h3.6m).");
  m.def(
      "downsample_to_25hz",
      [](const InputArray& values) {
        const auto frames = ArchiveFrames(values, "values");
        Eigen::MatrixXd out;
        {
          py::gil_scoped_release nogil;
          out = DownsampleEvenFrames(frames);
        }
        return ArchiveArray(std::move(out));
      },
      "values"_a,
      "The even frames 0, 2, 4, ... of a (T, 99) 50 Hz array: the 25 Hz frames the predictor and "
      "`foresight predict --frame` count.");
  m.def(
      "joint_positions",
      [](const InputArray& values) {
        const auto frames = ArchiveFrames(values, "values");
        const Eigen::Index T = frames.cols();
        std::vector<double> out(static_cast<std::size_t>(T) * kNumJoints * 3);
        {
          py::gil_scoped_release nogil;
          for (Eigen::Index t = 0; t < T; ++t) {
            const Eigen::Matrix3Xd p_HJ =
                CalcJointPositionsFromArchiveFrame(H36mSkeleton(), frames.col(t));
            std::memcpy(&out[t * kNumJoints * 3], p_HJ.data(), sizeof(double) * kNumJoints * 3);
          }
        }
        return OwningArray(std::move(out), {T, kNumJoints, 3});
      },
      "values"_a,
      "(T, 32, 3) joint positions p_HJ [m] of (T, 99) archive frames: the protocol's FK, root "
      "frame H with the archive's axes (+y up), root rotation identity (`foresight predict`'s "
      "truth).");
  m.def(
      "resolve_data_root", [](const std::string& data) { return ResolveDataRoot(data); },
      "data"_a = "",
      "The dataset root: data if non-empty, else $H36M_DIR, else ../shared/data/h3.6m. Raises "
      "InputError if it has no dataset/ folder.");
}

// ---------------------------------------------------------------------------------------------
// Scenarios

/// A scenario read from a file, with the dataset root its recording was checked against.
struct Scenario {
  sim::Scenario scenario;
  fs::path data_root;
};

Scenario LoadScenario(const fs::path& path, const std::string& data) {
  py::gil_scoped_release nogil;
  Scenario s;
  s.data_root = ResolveDataRoot(data);
  s.scenario = sim::ReadScenario(path, s.data_root);
  return s;
}

/// What `foresight validate` checks beyond reading: the predictor's model file.
void CheckModel(const Scenario& s) {
  if (s.scenario.predictor.forecaster == sim::ForecasterKind::kNone) return;
  py::gil_scoped_release nogil;
  sim::LoadScenarioModel(s.scenario.predictor, s.scenario.source);
}

std::atomic<bool> g_stop_requested{false};

void OnSigint(int) { g_stop_requested = true; }

/// On the main thread, Ctrl-C during a run stops it cleanly (outputs written, "complete":
/// false), as in `foresight run`; Python's handler would only see it after the run.
class ScopedSigint {
 public:
  explicit ScopedSigint(bool install) : installed_(install) {
    if (!installed_) return;
    struct sigaction action {};
    action.sa_handler = OnSigint;
    sigemptyset(&action.sa_mask);
    sigaction(SIGINT, &action, &previous_);
  }
  ~ScopedSigint() {
    if (installed_) sigaction(SIGINT, &previous_, nullptr);
  }
  ScopedSigint(const ScopedSigint&) = delete;
  ScopedSigint& operator=(const ScopedSigint&) = delete;

 private:
  bool installed_ = false;
  struct sigaction previous_ {};
};

// RunScenario keeps process-wide state (MuJoCo's handlers, the fatal hook of the running run)
// and the SIGINT handler is process-wide: one run at a time.
std::mutex g_run_mutex;

py::object Run(const Scenario& s, const fs::path& out, bool no_video, bool no_plots,
               bool progress) {
  sim::RunOptions options;
  options.out_dir = out;
  options.data_root = s.data_root;
  options.no_video = no_video;
  options.progress = progress;
  options.stop_requested = &g_stop_requested;
  sim::DerivedRunOutputs derived;
  sim::AddDerivedRunOutputs(!no_plots, &options, &derived);
  const py::module_ threading = py::module_::import("threading");
  const bool main_thread = threading.attr("current_thread")().is(threading.attr("main_thread")());
  // A copy: another thread may change the Scenario's fields while this one runs without the GIL.
  const sim::Scenario scenario = s.scenario;
  sim::RunSummary summary;
  bool interrupted = false;
  {
    py::gil_scoped_release nogil;
    const std::lock_guard<std::mutex> lock(g_run_mutex);
    g_stop_requested = false;
    const ScopedSigint sigint(main_thread);
    summary = sim::RunScenario(scenario, options);
    interrupted = !summary.complete && g_stop_requested;
  }
  for (const std::string& note : derived.notes) {
    if (PyErr_WarnEx(PyExc_RuntimeWarning, note.c_str(), 1) != 0) throw py::error_already_set();
  }
  // The program's exit codes 130 and 1, as exceptions; the outputs are written either way.
  if (interrupted) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  if (summary.video_requested && !summary.video_written) {
    throw std::runtime_error("video: " + summary.video_error);
  }
  if (!summary.complete) throw std::runtime_error("run incomplete: " + summary.error);
  return ToPython(summary.ToJson());
}

sim::ControllerMode ToControllerMode(const std::string& name) {
  sim::ControllerMode mode;
  if (!sim::StringToControllerMode(name, &mode)) {
    throw InputError("unknown controller '" + name +
                     "' (one of none, reactive, constant_velocity, gp, oracle)");
  }
  return mode;
}

sim::ForecasterKind ToForecasterKind(const std::string& name) {
  sim::ForecasterKind kind;
  if (!sim::StringToForecasterKind(name, &kind)) {
    throw InputError("unknown forecaster '" + name + "' (one of none, gp)");
  }
  return kind;
}

void BindScenarios(py::module_& m) {
  const char* run_doc =
      "Runs the scenario headless into `out` as `foresight run` does: log.csv, summary.json, "
      "scenario.yaml, video.mp4 (not with no_video), timeline.png (not with no_plots) and "
      "report.html; returns the summary as a dict equal to summary.json (non-finite numbers "
      "None). progress: the progress line on stderr. Ctrl-C stops the run with its outputs "
      "written and raises KeyboardInterrupt; a failed video raises RuntimeError('video: ...') "
      "after the logs are written (the program's exit code 1); a skipped or failed timeline or "
      "report is a RuntimeWarning.";
  py::class_<Scenario>(m, "Scenario",
                       "A scenario file, read and checked (keys, types, ranges, the recording), "
                       "with every default filled in. seed, controller, forecaster, model and "
                       "video can be changed before run(), as foresight run's --seed, "
                       "--controller, --no-predictor, --model and --no-video do.")
      .def("__repr__",
           [](const Scenario& s) {
             return "<foresight.Scenario " + s.scenario.name + " (" + s.scenario.source.string() +
                    "): " + sim::ControllerModeToString(s.scenario.controller.mode) + ", seed " +
                    std::to_string(s.scenario.seed) + ">";
           })
      .def_property_readonly("source", [](const Scenario& s) { return s.scenario.source; })
      .def_property_readonly("name", [](const Scenario& s) { return s.scenario.name; })
      .def_property_readonly("data_root", [](const Scenario& s) { return s.data_root; })
      .def_property_readonly(
          "duration", [](const Scenario& s) { return s.scenario.data.duration; }, "[s]")
      .def_property(
          "seed", [](const Scenario& s) { return s.scenario.seed; },
          [](Scenario& s, std::uint64_t seed) { s.scenario.seed = seed; })
      .def_property(
          "controller",
          [](const Scenario& s) {
            return std::string(sim::ControllerModeToString(s.scenario.controller.mode));
          },
          [](Scenario& s, const std::string& name) {
            s.scenario.controller.mode = ToControllerMode(name);
          },
          "controller.mode: none, reactive, constant_velocity, gp or oracle")
      .def_property(
          "forecaster",
          [](const Scenario& s) {
            return std::string(sim::ForecasterKindToString(s.scenario.predictor.forecaster));
          },
          [](Scenario& s, const std::string& name) {
            s.scenario.predictor.forecaster = ToForecasterKind(name);
          },
          "predictor.forecaster: gp or none")
      .def_property(
          "model", [](const Scenario& s) { return s.scenario.predictor.model; },
          [](Scenario& s, const std::string& model) { s.scenario.predictor.model = model; },
          "predictor.model ('' = the shipped models/p1_6d.fsgp)")
      .def_property(
          "video", [](const Scenario& s) { return s.scenario.recording.video; },
          [](Scenario& s, bool video) { s.scenario.recording.video = video; }, "recording.video")
      .def(
          "to_yaml", [](const Scenario& s) { return sim::WriteScenarioYaml(s.scenario); },
          "The resolved scenario as YAML (what a run writes to scenario.yaml before drawing "
          "`vary`).")
      .def("validate", &CheckModel,
           "Loads the predictor's model file and checks it against the scenario, as `foresight "
           "validate` does after reading.")
      .def("run", &Run, "out"_a, "no_video"_a = false, "no_plots"_a = false, "progress"_a = false,
           run_doc);

  m.def("load_scenario", &LoadScenario, "path"_a, "data"_a = "",
        "Reads and checks a scenario file (the recording against the dataset root data, default "
        "$H36M_DIR, else ../shared/data/h3.6m). Raises InputError 'file:line:col: problem'.");
  m.def(
      "validate_scenario",
      [](const fs::path& path, const std::string& data) {
        Scenario s = LoadScenario(path, data);
        CheckModel(s);
        return s;
      },
      "path"_a, "data"_a = "",
      "`foresight validate`: load_scenario, then the predictor's model file. Returns the "
      "Scenario.");
  m.def(
      "run_scenario",
      [](const fs::path& path, const fs::path& out, bool no_video, bool no_plots,
         std::optional<std::uint64_t> seed, const std::string& controller, const std::string& data,
         bool progress) {
        Scenario s = LoadScenario(path, data);
        if (seed.has_value()) s.scenario.seed = *seed;
        if (!controller.empty()) s.scenario.controller.mode = ToControllerMode(controller);
        return Run(s, out, no_video, no_plots, progress);
      },
      "path"_a, "out"_a, "no_video"_a = false, "no_plots"_a = false, "seed"_a = py::none(),
      "controller"_a = "", "data"_a = "", "progress"_a = false,
      "load_scenario(path, data), then Scenario.run: `foresight run PATH --out OUT [--seed N] "
      "[--controller MODE] [--no-video] [--no-plots]`.");
}

// The installed module is P/<FORESIGHT_PYTHON_INSTALL_DIR>/foresight*.so; the shipped files are
// in P/share/foresight (FORESIGHT_SHARE_FROM_MODULE, python/CMakeLists.txt).
void SetInstalledShareDirFromModulePath() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&SetInstalledShareDirFromModulePath), &info) == 0 ||
      info.dli_fname == nullptr) {
    return;
  }
  const fs::path module = info.dli_fname;
  sim::SetInstalledShareDir(
      (fs::absolute(module).parent_path() / FORESIGHT_SHARE_FROM_MODULE).lexically_normal());
}

}  // namespace

}  // namespace foresight::python

PYBIND11_MODULE(foresight, m) {
  using namespace foresight;
  using namespace foresight::python;
  m.doc() =
      "Foresight: GP forecasts of human motion (Human3.6M) and the MuJoCo safety simulation, "
      "with NumPy arrays. See README.md, section Python.";
  m.attr("__version__") = FORESIGHT_VERSION;
  SetInstalledShareDirFromModulePath();
  RegisterInputError(m);

  m.attr("VALUES_PER_FRAME") = kArchiveValuesPerFrame;
  m.attr("ARCHIVE_FPS") = kArchiveFps;
  m.attr("PROTOCOL_FPS") = kProtocolFps;
  m.attr("NUM_JOINTS") = kNumJoints;
  const std::span<const int> kept = KeptJoints();
  m.attr("KEPT_JOINTS") = py::tuple(py::cast(std::vector<int>(kept.begin(), kept.end())));
  m.attr("JOINT_NAMES") = py::tuple(py::cast(H36mSkeleton().name));

  m.def("default_model_path", &sim::DefaultModelPath,
        "The shipped default model: <source tree>/models/p1_6d.fsgp, or the installed "
        "<prefix>/share/foresight/models/p1_6d.fsgp.");
  m.def("share_dir", &sim::FindShareDir, "name"_a,
        "Where the shipped 'models', 'scripts' or 'scenarios' are (the source tree, else the "
        "install prefix).");
  m.def("configure_allocator_for_batch_work", &ConfigureAllocatorForBatchWork,
        "Opt-in, process-wide: glibc keeps freed memory for reuse (as the foresight program "
        "does), which makes drawing many samples several times faster; the resident memory then "
        "stays at its peak.");

  BindPredictor(m);
  BindArchive(m);
  BindScenarios(m);
}
