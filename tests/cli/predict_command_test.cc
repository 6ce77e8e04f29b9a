// Tests src/cli/predict_command.cc and window_forecast.cc through the foresight executable:
// `foresight predict --global --json` with a model without a root forecaster (constant velocity,
// checked against the archive's integrated root directly) and with the default model's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "common/test_util.h"
#include "foresight/predictor/model_file.h"
#include "foresight/predictor/motion_io.h"
#include "foresight/predictor/root_trajectory.h"

namespace foresight {
namespace {

using Eigen::Vector2d;

constexpr double kTolerance = 1e-9;  // m, rad (the JSON prints 17 significant digits)

std::filesystem::path DefaultModel() {
  return testing::TestDataDir().parent_path().parent_path() / "models/p1_6d.fsgp";
}

// Runs foresight with args and parses its stdout as JSON; fails on a non-zero exit.
nlohmann::json RunJson(const std::string& args) {
  const std::string command = (testing::BinaryDir() / "foresight").string() + " " + args;
  FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) throw std::runtime_error("cannot run " + command);
  std::string out;
  char buf[65536];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, pipe)) > 0;) out.append(buf, n);
  const int rc = pclose(pipe);
  if (rc != 0) throw std::runtime_error(command + " exited with " + std::to_string(rc));
  return nlohmann::json::parse(out);
}

std::string PredictArgs(const std::filesystem::path& model) {
  return "predict --model '" + model.string() +
         "' --subject S9 --action walking --sub 1 --frame 300 --stat-samples 50 --global --json";
}

TEST(PredictCommandTest, GlobalWithoutARootForecasterIsConstantVelocity) {
  PredictorModel model = LoadPredictorModel(DefaultModel());
  model.root.reset();
  model.calibration.position_scale.clear();
  const std::filesystem::path path = testing::ScratchDir() / "no_root.fsgp";
  SavePredictorModel(model, path);
  const nlohmann::json out = RunJson(PredictArgs(path));
  ASSERT_TRUE(out.contains("global"));
  const nlohmann::json& g = out["global"];
  EXPECT_EQ(g["frame"], "L");
  EXPECT_EQ(g["root_method"], "constant_velocity");
  EXPECT_NE(g["frame_note"].get<std::string>().find("no world placement"), std::string::npos);

  // The integrated root of the 50 Hz file: 25 Hz frame 300 is 50 Hz frame 600; the constant
  // velocity uses the last 5 intervals of 25 Hz poses (50 Hz frames 590 .. 600).
  const Motion m = ReadMotion(testing::DataRoot(), SequenceId{"S9", "walking", 1});
  const RootTrajectory root = IntegrateRootTrajectory(m.values, 0, m.num_frames() - 1);
  const int f0 = 600;
  const double h = root.heading[f0];
  const Vector2d forward(std::sin(h), std::cos(h)), lateral(std::cos(h), -std::sin(h));  // (x, z)
  const Vector2d v = (root.position[f0] - root.position[f0 - 10]) / 0.2;
  const double yaw_rate = (root.heading[f0] - root.heading[f0 - 10]) / 0.2;
  const nlohmann::json& r = g["root"];
  for (const int k : {1, 10, 25, 50}) {
    const double tau = 0.04 * k;
    EXPECT_NEAR(r["mean"]["forward"][k - 1].get<double>(), v.dot(forward) * tau, kTolerance);
    EXPECT_NEAR(r["mean"]["lateral"][k - 1].get<double>(), v.dot(lateral) * tau, kTolerance);
    EXPECT_NEAR(r["mean"]["yaw"][k - 1].get<double>(), yaw_rate * tau, kTolerance);
    EXPECT_NEAR(r["sd"]["forward"][k - 1].get<double>(), 0.25 * tau * tau, 1e-12);
    EXPECT_EQ(r["sd"]["yaw"][k - 1].get<double>(), 0.0);
    const Vector2d d = root.position[f0 + 2 * k] - root.position[f0];
    EXPECT_NEAR(r["truth"]["forward"][k - 1].get<double>(), d.dot(forward), kTolerance);
    EXPECT_NEAR(r["truth"]["lateral"][k - 1].get<double>(), d.dot(lateral), kTolerance);
    // Steps: the root in L is (lateral, 0, forward); a joint is the body mean in H turned by the
    // yaw and carried to the root.
    const nlohmann::json& step = g["steps"][k - 1];
    EXPECT_NEAR(step["root_mean"][0].get<double>(), v.dot(lateral) * tau, kTolerance);
    EXPECT_NEAR(step["root_mean"][2].get<double>(), v.dot(forward) * tau, kTolerance);
    EXPECT_NEAR(step["root_truth"][0].get<double>(), d.dot(lateral), kTolerance);
    EXPECT_NEAR(step["root_truth"][2].get<double>(), d.dot(forward), kTolerance);
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(yaw_rate * tau, Eigen::Vector3d::UnitY()).toRotationMatrix();
    const nlohmann::json& body = out["steps"][k - 1]["mean"][5];
    const Eigen::Vector3d p_HJ(body[0].get<double>(), body[1].get<double>(), body[2].get<double>());
    const Eigen::Vector3d expected =
        R * p_HJ + Eigen::Vector3d(v.dot(lateral) * tau, 0.0, v.dot(forward) * tau);
    for (int c = 0; c < 3; ++c) {
      EXPECT_NEAR(step["mean"][5][c].get<double>(), expected[c], kTolerance) << "k " << k;
    }
  }
}

TEST(PredictCommandTest, GlobalWithTheDefaultModel) {
  const PredictorModel model = LoadPredictorModel(DefaultModel());
  const nlohmann::json out = RunJson(PredictArgs(DefaultModel()));
  const nlohmann::json& g = out["global"];
  EXPECT_EQ(g["root_method"], model.root ? "learned" : "constant_velocity");
  ASSERT_EQ(g["steps"].size(), 50u);
  ASSERT_EQ(g["root"]["mean"]["forward"].size(), 50u);
  for (const int k : {1, 25, 50}) {
    const nlohmann::json& step = g["steps"][k - 1];
    EXPECT_NEAR(step["root_mean"][2].get<double>(),
                g["root"]["mean"]["forward"][k - 1].get<double>(), kTolerance);
    EXPECT_NEAR(step["root_mean"][0].get<double>(),
                g["root"]["mean"]["lateral"][k - 1].get<double>(), kTolerance);
    EXPECT_GT(g["root"]["sd"]["forward"][k - 1].get<double>(), 0.0);
    EXPECT_EQ(step["mean"].size(), 16u);
    EXPECT_GT(step["root_radius95"].get<double>(), 0.0);
  }
}

}  // namespace
}  // namespace foresight
