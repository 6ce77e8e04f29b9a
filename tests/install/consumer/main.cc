// Uses the installed Foresight package: forecasts one window of S9 walking with the installed
// default model and its joint positions (Foresight::predictor; the README's example), and reads
// the installed smoke scenario and prints the MuJoCo version (Foresight::sim).
// Usage: consumer DATA_ROOT. Exit 0 if the forecast and its positions are finite.
#include <cstdio>
#include <exception>

#include "foresight/predictor/forecast.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/sim/mujoco_version.h"
#include "foresight/sim/scenario.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: consumer DATA_ROOT\n");
    return 2;
  }
  try {
    const foresight::MotionPredictor predictor(foresight::LoadPredictorModel(CONSUMER_MODEL));
    const foresight::Motion motion = foresight::ReadMotion(argv[1], {"S9", "walking", 1});
    // The first H frames at 25 Hz (every second 50 Hz archive frame), oldest first.
    const int h = predictor.num_input_frames();
    const Eigen::MatrixXd past = motion.values(Eigen::all, Eigen::seqN(0, h, 2));
    const foresight::Forecast forecast = predictor.CalcForecast(past);
    const foresight::Occupancy occupancy =
        predictor.CalcOccupancyLinearized(forecast, past.rightCols(1));
    const bool finite = forecast.mean.allFinite() && occupancy.mean_p_HJ.back().allFinite();
    std::printf("forecast: %d steps x %d groups, %d joint positions per step, %s\n",
                forecast.num_steps, forecast.num_groups,
                static_cast<int>(occupancy.mean_p_HJ.back().cols()),
                finite ? "finite" : "NOT FINITE");

    const foresight::sim::Scenario scenario = foresight::sim::ReadScenario(CONSUMER_SCENARIO);
    std::printf("scenario %s: %s, %.1f s; MuJoCo %s\n", scenario.name.c_str(),
                scenario.data.sequence.ToString().c_str(), scenario.data.duration,
                foresight::sim::MujocoVersion().c_str());
    return finite && forecast.mean.rows() == forecast.num_steps ? 0 : 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "consumer: %s\n", e.what());
    return 1;
  }
}
