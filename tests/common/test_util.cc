// Implementation of tests/common/test_util.h.
#include "common/test_util.h"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace foresight::testing {

std::filesystem::path DataRoot() {
  if (const char* env = std::getenv("H36M_DIR"); env != nullptr && *env != '\0') return env;
  return std::filesystem::path(FORESIGHT_TEST_SHARED_DIR) / "data" / "h3.6m";
}

std::filesystem::path FixturesDir() {
  return std::filesystem::path(FORESIGHT_TEST_SHARED_DIR) / "fixtures";
}

std::filesystem::path TestDataDir() {
  return std::filesystem::path(FORESIGHT_TEST_SOURCE_DIR) / "tests" / "testdata";
}

std::filesystem::path BinaryDir() { return FORESIGHT_TEST_BINARY_DIR; }

std::filesystem::path ScratchDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info != nullptr ? std::string(info->test_suite_name()) + "." + info->name()
                                     : std::string("no_test");
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  const auto dir = BinaryDir() / "test_scratch" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

nlohmann::json LoadJson(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path.string());
  try {
    return nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw std::runtime_error(path.string() + ": " + e.what());
  }
}

Eigen::MatrixXd JsonToMatrix(const nlohmann::json& j) {
  if (!j.is_array()) throw std::runtime_error("JsonToMatrix: not an array");
  if (j.empty()) return Eigen::MatrixXd(0, 0);
  if (!j[0].is_array()) return JsonToVector(j);
  const auto rows = static_cast<Eigen::Index>(j.size());
  const auto cols = static_cast<Eigen::Index>(j[0].size());
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index r = 0; r < rows; ++r) {
    if (static_cast<Eigen::Index>(j[r].size()) != cols) {
      throw std::runtime_error("JsonToMatrix: ragged rows");
    }
    for (Eigen::Index c = 0; c < cols; ++c) m(r, c) = j[r][c].get<double>();
  }
  return m;
}

Eigen::VectorXd JsonToVector(const nlohmann::json& j) {
  if (!j.is_array()) throw std::runtime_error("JsonToVector: not an array");
  Eigen::VectorXd v(static_cast<Eigen::Index>(j.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) v(i) = j[i].get<double>();
  return v;
}

double RelativeDifference(const Eigen::Ref<const Eigen::MatrixXd>& a,
                          const Eigen::Ref<const Eigen::MatrixXd>& b, double floor) {
  const double scale = std::max(b.cwiseAbs().maxCoeff(), floor);
  const double diff = (a - b).cwiseAbs().maxCoeff();
  return scale > 0 ? diff / scale : diff;
}

namespace {
::testing::AssertionResult ShapeMismatch(const Eigen::Ref<const Eigen::MatrixXd>& a,
                                         const Eigen::Ref<const Eigen::MatrixXd>& b) {
  return ::testing::AssertionFailure()
         << "shape " << a.rows() << "x" << a.cols() << " vs " << b.rows() << "x" << b.cols();
}
}  // namespace

::testing::AssertionResult CompareMatrices(const Eigen::Ref<const Eigen::MatrixXd>& a,
                                           const Eigen::Ref<const Eigen::MatrixXd>& b,
                                           double tolerance) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return ShapeMismatch(a, b);
  if (a.size() == 0) return ::testing::AssertionSuccess();
  Eigen::Index r = 0, c = 0;
  const double worst = (a - b).cwiseAbs().maxCoeff(&r, &c);
  if (!(worst <= tolerance)) {
    return ::testing::AssertionFailure()
           << "max |a - b| = " << worst << " > " << tolerance << " at (" << r << ", " << c
           << "): a = " << a(r, c) << ", b = " << b(r, c);
  }
  return ::testing::AssertionSuccess();
}

::testing::AssertionResult CompareMatricesRelative(const Eigen::Ref<const Eigen::MatrixXd>& a,
                                                   const Eigen::Ref<const Eigen::MatrixXd>& b,
                                                   double tolerance) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return ShapeMismatch(a, b);
  if (a.size() == 0) return ::testing::AssertionSuccess();
  const double rel = RelativeDifference(a, b);
  if (!(rel <= tolerance)) {
    Eigen::Index r = 0, c = 0;
    (a - b).cwiseAbs().maxCoeff(&r, &c);
    return ::testing::AssertionFailure()
           << "relative difference " << rel << " > " << tolerance << "; worst at (" << r << ", "
           << c << "): a = " << a(r, c) << ", b = " << b(r, c);
  }
  return ::testing::AssertionSuccess();
}

}  // namespace foresight::testing
