// The C++ side of tests/python/test_forecast.py: one window's forecast, occupancies and samples
// straight from the predictor API, written as raw doubles (little-endian, C order of the shape
// the Python module returns) plus index.json naming each file's shape, so that the test can
// require the module's arrays to be these bits.
//
// Usage: python_forecast_dump MODEL ARCHIVE_FILE FRAME OCC_SAMPLES SAMPLES SEED SAMPLING OUT_DIR
//   FRAME: the last observed 25 Hz frame of the window (the even frames of the 50 Hz file).
#include <Eigen/Core>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "foresight/predictor/dataset.h"
#include "foresight/predictor/forecast.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/skeleton.h"

namespace {

namespace fs = std::filesystem;

struct Writer {
  fs::path dir;
  nlohmann::json index = nlohmann::json::object();

  void Write(const std::string& name, const std::vector<double>& values,
             const std::vector<long>& shape) {
    std::ofstream out(dir / (name + ".f64"), std::ios::binary);
    out.write(reinterpret_cast<const char*>(values.data()),
              static_cast<std::streamsize>(values.size() * sizeof(double)));
    if (!out) throw std::runtime_error("cannot write " + name);
    index[name] = shape;
  }
  /// A matrix as the (rows, cols) C-ordered array.
  void WriteMatrix(const std::string& name, const Eigen::MatrixXd& m) {
    std::vector<double> v;
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) v.push_back(m(r, c));
    }
    Write(name, v, {static_cast<long>(m.rows()), static_cast<long>(m.cols())});
  }
  void WriteOccupancy(const std::string& prefix, const foresight::Occupancy& occ) {
    const int K = occ.num_steps() + 1, J = foresight::kNumJoints;
    std::vector<double> mean, sigma, cov, radius;
    for (int k = 0; k < K; ++k) {
      for (int j = 0; j < J; ++j) {
        for (int a = 0; a < 3; ++a) {
          mean.push_back(occ.mean_p_HJ[k](a, j));
          sigma.push_back(occ.sigma_p_HJ[k](a, j));
          for (int b = 0; b < 3; ++b) cov.push_back(occ.cov_p_HJ[k][j](a, b));
        }
        radius.push_back(occ.CalcRadius95(k, j));
      }
    }
    Write(prefix + "mean_p_HJ", mean, {K, J, 3});
    Write(prefix + "sigma_p_HJ", sigma, {K, J, 3});
    Write(prefix + "cov_p_HJ", cov, {K, J, 3, 3});
    Write(prefix + "radius95", radius, {K, J});
  }
};

}  // namespace

int main(int argc, char** argv) {
  if (argc != 9) {
    std::fprintf(stderr,
                 "usage: %s MODEL ARCHIVE_FILE FRAME OCC_SAMPLES SAMPLES SEED SAMPLING OUT_DIR\n",
                 argv[0]);
    return 2;
  }
  try {
    using namespace foresight;
    const MotionPredictor predictor(LoadPredictorModel(argv[1]));
    const Eigen::MatrixXd values_50hz = ReadArchiveFile(argv[2]);
    const int frame = std::atoi(argv[3]);
    const int occ_samples = std::atoi(argv[4]), samples = std::atoi(argv[5]);
    const std::uint64_t seed = std::strtoull(argv[6], nullptr, 10);
    const SamplingMode mode = StringToSamplingMode(argv[7]);
    Writer w{argv[8]};
    fs::create_directories(w.dir);

    const Eigen::MatrixXd values = DownsampleEvenFrames(values_50hz);
    const int H = predictor.num_input_frames();
    const Eigen::MatrixXd past = values.middleCols(frame - H + 1, H);
    const Forecast f = predictor.CalcForecast(past);

    w.WriteMatrix("archive", values_50hz.transpose());
    w.WriteMatrix("mean", f.mean);
    w.WriteMatrix("psi", f.psi);
    w.WriteMatrix("noise_var", f.noise_var);
    w.WriteMatrix("marginal_variance", f.CalcMarginalVariance());
    std::vector<double> covs;
    for (int g = 0; g < f.num_groups; ++g) {
      const Eigen::MatrixXd c = f.CalcCovariance(g);
      for (int r = 0; r < f.num_steps; ++r) {
        for (int s = 0; s < f.num_steps; ++s) covs.push_back(c(r, s));
      }
    }
    w.Write("covariances", covs, {f.num_groups, f.num_steps, f.num_steps});

    const SamplingOptions occ_options{occ_samples, mode, seed};
    w.WriteOccupancy("occupancy_", predictor.CalcOccupancy(f, past.col(H - 1), occ_options));
    w.WriteOccupancy("linearized_", predictor.CalcOccupancyLinearized(f, past.col(H - 1)));

    const SamplingOptions options{samples, mode, seed};
    const PositionTrajectories traj = predictor.SamplePositions(f, options);
    std::vector<double> positions;
    for (const auto& s : traj.p_HJ) {
      for (const Eigen::Matrix3Xd& p : s) {
        for (int j = 0; j < kNumJoints; ++j) {
          for (int a = 0; a < 3; ++a) positions.push_back(p(a, j));
        }
      }
    }
    w.Write("sample_positions", positions, {samples, f.num_steps, kNumJoints, 3});
    std::vector<double> features;
    for (const Eigen::MatrixXd& d : predictor.SampleFeatures(f, options)) {
      for (int t = 0; t < f.num_steps; ++t) {
        for (Eigen::Index i = 0; i < d.rows(); ++i) features.push_back(d(i, t));
      }
    }
    w.Write("sample_features", features,
            {samples, f.num_steps, predictor.model().norm.num_features()});

    std::ofstream(w.dir / "index.json") << w.index.dump(1) << "\n";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
