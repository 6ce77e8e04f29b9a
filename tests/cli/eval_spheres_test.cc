// Tests src/cli/eval_spheres.cc through the foresight executable: `foresight eval --protocol
// spheres` on the first windows of S9 and S11, its metrics.json read back and checked against
// what its numbers must satisfy between them.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "common/test_util.h"

namespace foresight {
namespace {

constexpr int kWindows = 80;
constexpr int kSteps = 50;

nlohmann::json RunSpheres(const std::filesystem::path& out) {
  const std::filesystem::path model =
      testing::TestDataDir().parent_path().parent_path() / "models/p1_6d.fsgp";
  const std::string command = (testing::BinaryDir() / "foresight").string() + " eval --model '" +
                              model.string() + "' --protocol spheres --max-windows " +
                              std::to_string(kWindows) + " --no-plots --out '" + out.string() +
                              "' > /dev/null";
  if (std::system(command.c_str()) != 0) throw std::runtime_error("failed: " + command);
  std::ifstream in(out / "metrics.json");
  return nlohmann::json::parse(in);
}

TEST(EvalSpheresTest, GroupsAddUpToThePooledCoverageAndTheFixedJointsAreLeftOut) {
  const std::filesystem::path out = testing::ScratchDir() / "eval_spheres";
  const nlohmann::json m = RunSpheres(out);
  EXPECT_EQ(m["configuration"]["protocol"], "spheres");
  EXPECT_EQ(m["selection"]["num_windows"], kWindows);
  ASSERT_EQ(m["configuration"]["joints"].size(), 17u);

  // Every counted joint is in exactly one group.
  int joints_in_groups = 0;
  for (const auto& [name, g] : m["by_joint_group"].items()) joints_in_groups += g["joints"].size();
  EXPECT_EQ(joints_in_groups, 17);

  bool factors_change_something = false;
  for (int k = 0; k < kSteps; ++k) {
    // The pooled share is the joint-weighted mean of the groups': with the root applied over all
    // 17 joints, frozen over the 14 that move (the hips group is fixed by the skeleton there).
    double applied = 0.0, frozen = 0.0;
    int moving = 0;
    for (const auto& [name, g] : m["by_joint_group"].items()) {
      const double n = static_cast<double>(g["joints"].size());
      applied += n * g["root_applied"][k].get<double>();
      if (name == "hips") {
        EXPECT_TRUE(g["frozen_root"][k].is_null()) << k;
        continue;
      }
      frozen += n * g["frozen_root"][k].get<double>();
      moving += static_cast<int>(n);
    }
    EXPECT_EQ(moving, 14);
    EXPECT_NEAR(applied / 17.0, m["root_applied"]["calibrated"][k].get<double>(), 1e-12) << k;
    EXPECT_NEAR(frozen / 14.0, m["frozen_root"]["calibrated"][k].get<double>(), 1e-12) << k;
    for (const char* scope : {"root_applied", "frozen_root"}) {
      for (const char* kind : {"raw", "calibrated"}) {
        const double v = m[scope][kind][k].get<double>();
        EXPECT_GE(v, 0.0);
        EXPECT_LE(v, 1.0);
      }
      factors_change_something |= m[scope]["raw"][k] != m[scope]["calibrated"][k];
    }
  }
  EXPECT_TRUE(factors_change_something);
  // One row per activity bin of the model's calibration (five).
  EXPECT_EQ(m["by_activity"].size(), 5u);

  std::ifstream md(out / "report.md");
  const std::string report((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(report.find("| hands | frozen root |"), std::string::npos);
  EXPECT_NE(report.find("| hips | frozen root | - | - | - | - | - | - |"), std::string::npos);
}

}  // namespace
}  // namespace foresight
