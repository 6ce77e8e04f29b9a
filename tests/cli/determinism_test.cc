// Determinism (issue 12) through the foresight executable: two runs of one scenario and seed give
// byte-identical log.csv, the same predictions.csv and summary.json apart from wall-clock fields;
// eval with 1 and 2 threads gives the same metrics.json apart from timing; two trainings of a small
// slice give models with identical parameters.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_test_util.h"
#include "foresight/predictor/model_file.h"

namespace foresight {
namespace {

namespace fs = std::filesystem;
using testing::ReadBytes;
using testing::RunForesight;

/// j without the fields at the given JSON pointers (those absent are ignored).
nlohmann::json Without(nlohmann::json j, std::initializer_list<const char*> pointers) {
  for (const char* p : pointers) {
    const nlohmann::json::json_pointer ptr(p);
    if (j.contains(ptr)) j.at(ptr.parent_pointer()).erase(ptr.back());
  }
  return j;
}

/// The first difference between two JSON values as "pointer: a vs b" ("" if equal; NaN is
/// written as null, so equal JSON text is equal values).
std::string FirstDifference(const nlohmann::json& a, const nlohmann::json& b) {
  for (const auto& d : nlohmann::json::diff(a, b)) {
    const std::string path = d["path"];
    const nlohmann::json::json_pointer ptr(path);
    return path + ": " + (a.contains(ptr) ? a.at(ptr).dump() : "absent") + " vs " +
           (b.contains(ptr) ? b.at(ptr).dump() : "absent");
  }
  return "";
}

TEST(DeterminismTest, RunRepeatsExactly) {
  const fs::path scratch = testing::ScratchDir();
  const std::string scenario = (testing::SourceDir() / "scenarios/smoke.yaml").string();
  for (const char* name : {"a", "b"}) {
    auto r = RunForesight("run '" + scenario + "' --out '" + (scratch / name).string() +
                              "' --data '" + testing::DataRoot().string() + "' --quiet --no-video",
                          scratch / (std::string(name) + ".log"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  const std::string log_a = ReadBytes(scratch / "a/log.csv");
  ASSERT_GT(log_a.size(), 1000u);
  EXPECT_TRUE(log_a == ReadBytes(scratch / "b/log.csv")) << "log.csv differs";
  // predictions.csv: identical apart from its wall-clock column, latency_ms (the third).
  const auto without_latency = [](const std::string& csv) {
    std::string out;
    std::istringstream in(csv);
    for (std::string line; std::getline(in, line);) {
      const auto first = line.find(','), second = line.find(',', first + 1),
                 third = line.find(',', second + 1);
      out += line.substr(0, second) + line.substr(third) + "\n";
    }
    return out;
  };
  const std::string predictions_a = without_latency(ReadBytes(scratch / "a/predictions.csv"));
  ASSERT_GT(predictions_a.size(), 1000u);
  EXPECT_TRUE(predictions_a == without_latency(ReadBytes(scratch / "b/predictions.csv")))
      << "predictions.csv differs";
  EXPECT_EQ(ReadBytes(scratch / "a/scenario.yaml"), ReadBytes(scratch / "b/scenario.yaml"));
  // Wall-clock fields: the run's wall time and real-time factor, the forecaster's latency.
  const auto clean = [](const nlohmann::json& j) {
    return Without(j, {"/run_wall_time", "/rtf", "/prediction/latency_ms"});
  };
  const nlohmann::json a = testing::LoadJson(scratch / "a/summary.json");
  const nlohmann::json b = testing::LoadJson(scratch / "b/summary.json");
  ASSERT_TRUE(a.contains("prediction") && a["prediction"].contains("latency_ms"));
  ASSERT_EQ(a["prediction"]["num_updates"], 75);  // the GP forecaster ran
  EXPECT_EQ(clean(a), clean(b)) << FirstDifference(clean(a), clean(b));
}

TEST(DeterminismTest, EvalDoesNotDependOnTheThreadCount) {
  const fs::path scratch = testing::ScratchDir();
  const std::string model = (testing::SourceDir() / "models/p1_6d.fsgp").string();
  for (const char* threads : {"1", "2"}) {
    const fs::path out = scratch / (std::string("threads_") + threads);
    auto r = RunForesight("eval --model '" + model + "' --data '" + testing::DataRoot().string() +
                              "' --protocol p1 --max-windows 6 --samples 40 --latency-repeats 10 "
                              "--no-plots --threads " +
                              threads + " --out '" + out.string() + "'",
                          scratch / (std::string("eval_") + threads + ".log"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  // Timing fields (and the thread count and command line that differ on purpose).
  const auto clean = [](const nlohmann::json& j) {
    return Without(j, {"/wall_seconds", "/efficiency/forecast_latency_ms_median",
                       "/efficiency/positions_latency_50_samples_ms_median",
                       "/efficiency/positions_latency_1000_samples_ms_median",
                       "/configuration/command", "/configuration/num_threads"});
  };
  const nlohmann::json a = testing::LoadJson(scratch / "threads_1/metrics.json");
  const nlohmann::json b = testing::LoadJson(scratch / "threads_2/metrics.json");
  ASSERT_EQ(a["configuration"]["num_threads"], 1);
  ASSERT_EQ(b["configuration"]["num_threads"], 2);
  ASSERT_TRUE(a.contains("methods"));
  EXPECT_EQ(clean(a), clean(b)) << FirstDifference(clean(a), clean(b));
  EXPECT_EQ(ReadBytes(scratch / "threads_1/skeleton_strip.json"),
            ReadBytes(scratch / "threads_2/skeleton_strip.json"));
}

TEST(DeterminismTest, TrainRepeatsExactly) {
  const fs::path scratch = testing::ScratchDir();
  for (const char* name : {"a", "b"}) {
    auto r = RunForesight("train --data '" + testing::DataRoot().string() +
                              "' --subjects S1 --actions walking --epochs 1 --minibatch 1024 "
                              "--inducing 8 --val-from train --root-epochs 1 --out '" +
                              (scratch / (std::string(name) + ".fsgp")).string() + "'",
                          scratch / (std::string(name) + ".log"));
    ASSERT_EQ(r.exit_code, 0) << r.output;
  }
  const PredictorModel a = LoadPredictorModel(scratch / "a.fsgp");
  const PredictorModel b = LoadPredictorModel(scratch / "b.fsgp");
  ASSERT_GT(a.params.data().size(), 0);
  EXPECT_TRUE(a.params.data() == b.params.data()) << "body parameters differ";
  EXPECT_TRUE(a.norm.mean == b.norm.mean && a.norm.std == b.norm.std &&
              a.norm.active == b.norm.active && a.norm.feature_mean == b.norm.feature_mean);
  ASSERT_TRUE(a.root.has_value() && b.root.has_value());
  EXPECT_TRUE(a.root->params.data() == b.root->params.data()) << "root parameters differ";
  EXPECT_TRUE(a.root->input_scale == b.root->input_scale);
  EXPECT_TRUE(a.root->output_scale == b.root->output_scale);
  EXPECT_TRUE(a.root->noise_a == b.root->noise_a && a.root->noise_speed == b.root->noise_speed &&
              a.root->noise_yaw_rate == b.root->noise_yaw_rate);
  EXPECT_EQ(a.calibration.feature_scale, b.calibration.feature_scale);
  EXPECT_EQ(a.calibration.position_scale, b.calibration.position_scale);
  ASSERT_FALSE(a.calibration.activity_feature_scale.empty());  // the default trains the bins
  EXPECT_EQ(a.calibration.activity_feature_scale, b.calibration.activity_feature_scale);
  ASSERT_EQ(a.calibration.activity_scale_mixture.size(),
            b.calibration.activity_scale_mixture.size());
  for (std::size_t i = 0; i < a.calibration.activity_scale_mixture.size(); ++i) {
    EXPECT_EQ(a.calibration.activity_scale_mixture[i].wide,
              b.calibration.activity_scale_mixture[i].wide);
  }
  EXPECT_EQ(a.provenance.best_val_nll, b.provenance.best_val_nll);
  EXPECT_EQ(a.provenance.best_epoch, b.provenance.best_epoch);
}

}  // namespace
}  // namespace foresight
