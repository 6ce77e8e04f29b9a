// Shared helpers for the GoogleTest suites: where the shared data and fixtures live, matrix
// comparison in the style of Drake's CompareMatrices, and fixture loading.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace foresight::testing {

/// The Human3.6M root: $H36M_DIR if set, else ../shared/data/h3.6m beside the source tree.
std::filesystem::path DataRoot();
/// ../shared/fixtures beside the source tree.
std::filesystem::path FixturesDir();
/// tests/testdata in the source tree.
std::filesystem::path TestDataDir();
/// The build tree (for the foresight executable and scratch files).
std::filesystem::path BinaryDir();
/// A fresh, empty scratch directory under the build tree, unique to the running test.
std::filesystem::path ScratchDir();

/// Parses a JSON file; fails the test (throws) with the path if it cannot.
nlohmann::json LoadJson(const std::filesystem::path& path);

/// Reads a nested JSON list (row-major) into a matrix. A 1-D list becomes a column vector.
Eigen::MatrixXd JsonToMatrix(const nlohmann::json& j);
/// Reads a JSON list of numbers into a vector.
Eigen::VectorXd JsonToVector(const nlohmann::json& j);

/// max|a - b| / max(|b|, floor): the "relative difference" of the fixtures' README.
double RelativeDifference(const Eigen::Ref<const Eigen::MatrixXd>& a,
                          const Eigen::Ref<const Eigen::MatrixXd>& b, double floor = 0.0);

/// Passes when a and b have the same shape and max|a - b| <= tolerance (absolute), reporting the
/// worst entry otherwise.
::testing::AssertionResult CompareMatrices(const Eigen::Ref<const Eigen::MatrixXd>& a,
                                           const Eigen::Ref<const Eigen::MatrixXd>& b,
                                           double tolerance);
/// The same with the fixtures' relative measure: RelativeDifference(a, b) <= tolerance.
::testing::AssertionResult CompareMatricesRelative(const Eigen::Ref<const Eigen::MatrixXd>& a,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& b,
                                                   double tolerance);

}  // namespace foresight::testing
