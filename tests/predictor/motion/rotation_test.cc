// Tests predictor/src/motion/rotation.cc: conversions between every pair of representations,
// the archive's sign convention on closed forms, theta = 0 and theta near pi, Euler near gimbal
// lock.
#include "foresight/predictor/rotation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "common/test_util.h"
#include "foresight/predictor/error.h"

namespace foresight {
namespace {

using testing::CompareMatrices;

constexpr double kTol = 1e-12;     // rad or unitless matrix entries
constexpr double kMaTol = 2.5e-7;  // MA's eps: ExpmapToRotation vs the exact map
constexpr double kPi = std::numbers::pi;

Eigen::Matrix3d Rx(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).matrix(); }
Eigen::Matrix3d Ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).matrix(); }
Eigen::Matrix3d Rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix(); }

// Uniformly random rotations (Shoemake's method via a normalised Gaussian quaternion).
std::vector<Eigen::Matrix3d> RandomRotations(int n, unsigned seed) {
  std::mt19937 gen(seed);
  std::normal_distribution<double> normal;
  std::vector<Eigen::Matrix3d> out;
  for (int i = 0; i < n; ++i) {
    Eigen::Quaterniond q(normal(gen), normal(gen), normal(gen), normal(gen));
    out.push_back(q.normalized().toRotationMatrix());
  }
  return out;
}

::testing::AssertionResult IsRotation(const Eigen::Matrix3d& R) {
  const double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > kTol) return ::testing::AssertionFailure() << "R^T R - I = " << orth;
  if (std::abs(R.determinant() - 1.0) > kTol) {
    return ::testing::AssertionFailure() << "det R = " << R.determinant();
  }
  return ::testing::AssertionSuccess();
}

TEST(RotationTest, ExpmapIsTransposedRodrigues) {
  // Archive convention: R = exp(-[r]x). 90 degrees about each axis, written out by hand.
  const double h = kPi / 2;
  Eigen::Matrix3d expected_x, expected_y, expected_z;
  expected_x << 1, 0, 0, 0, 0, 1, 0, -1, 0;  // Rx(-90 deg)
  expected_y << 0, 0, -1, 0, 1, 0, 1, 0, 0;  // Ry(-90 deg)
  expected_z << 0, 1, 0, -1, 0, 0, 0, 0, 1;  // Rz(-90 deg)
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Vector3d r = h * Eigen::Vector3d::Unit(axis);
    const Eigen::Matrix3d& expected = axis == 0 ? expected_x : axis == 1 ? expected_y : expected_z;
    EXPECT_TRUE(CompareMatrices(ExactExpmapToRotation(r), expected, kTol));
    // MA's eps scales the angle by theta / (theta + eps): off by ~1e-7 (kMaTol).
    EXPECT_TRUE(CompareMatrices(ExpmapToRotation(r), expected, kMaTol));
    EXPECT_FALSE(CompareMatrices(ExpmapToRotation(r), expected, 1e-9));
  }
  // And the same against an independent construction for a generic vector.
  const Eigen::Vector3d r(0.3, -1.1, 0.7);
  const Eigen::Matrix3d standard = Eigen::AngleAxisd(r.norm(), r.normalized()).matrix();
  EXPECT_TRUE(CompareMatrices(ExactExpmapToRotation(r), standard.transpose(), kTol));
  EXPECT_TRUE(CompareMatrices(ExpmapToRotation(r), standard.transpose(), kMaTol));
}

TEST(RotationTest, ExpmapToRotationIsMartinezFormula) {
  // MA expmap2rotmat with eps = float32 eps, written out for r = (1e-7, 0, 0): K = [k]x with
  // k = 1e-7 / (1e-7 + eps) = 0.456..., R_MA(2, 1) = sin(1e-7) k and R = R_MA^T.
  const double eps = 1.1920928955078125e-07;
  const Eigen::Matrix3d R = ExpmapToRotation(Eigen::Vector3d(1e-7, 0, 0));
  const double k = 1e-7 / (1e-7 + eps);
  EXPECT_NEAR(R(1, 2), std::sin(1e-7) * k, 1e-22);
  EXPECT_NEAR(R(2, 1), -std::sin(1e-7) * k, 1e-22);
  EXPECT_NEAR(R(1, 1), 1.0 - (1.0 - std::cos(1e-7)) * k * k, 1e-16);
  EXPECT_TRUE(
      CompareMatrices(ExpmapToRotation(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity(), 0.0));
  // Everywhere within ~1.2e-7 of the exact map.
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d r(u(gen), u(gen), u(gen));
    const double scale = std::pow(10.0, -8.0 * (i % 5) / 4.0);  // 1 .. 1e-8
    EXPECT_TRUE(
        CompareMatrices(ExpmapToRotation(scale * r), ExactExpmapToRotation(scale * r), kMaTol));
  }
}

TEST(RotationTest, ExpmapAtZeroAndTiny) {
  EXPECT_TRUE(
      CompareMatrices(ExpmapToRotation(Eigen::Vector3d::Zero()), Eigen::Matrix3d::Identity(), 0.0));
  EXPECT_TRUE(
      CompareMatrices(RotationToExpmap(Eigen::Matrix3d::Identity()), Eigen::Vector3d::Zero(), 0.0));
  for (double theta : {1e-15, 1e-10, 1e-7, 1e-6, 2e-6, 1e-4}) {
    const Eigen::Vector3d r = theta * Eigen::Vector3d(0.6, -0.0, 0.8);
    const Eigen::Matrix3d R = ExactExpmapToRotation(r);
    EXPECT_TRUE(IsRotation(R)) << theta;
    // First order: R = I - [r]x.
    Eigen::Matrix3d K;
    K << 0, -r.z(), r.y(), r.z(), 0, -r.x(), -r.y(), r.x(), 0;
    EXPECT_TRUE(CompareMatrices(R, Eigen::Matrix3d::Identity() - K, theta * theta));
    EXPECT_TRUE(CompareMatrices(RotationToExpmap(R), r, 1e-15 + 1e-9 * theta)) << theta;
  }
}

TEST(RotationTest, ExpmapNearPi) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -2).normalized();
  for (double theta : {kPi - 1e-3, kPi - 1e-7, kPi - 1e-10}) {
    const Eigen::Vector3d r = theta * axis;
    const Eigen::Vector3d back = RotationToExpmap(ExactExpmapToRotation(r));
    EXPECT_TRUE(CompareMatrices(back, r, 1e-8)) << theta;
  }
  // At exactly pi, -r and r are the same rotation: either is fine, the matrix must match.
  const Eigen::Vector3d r = kPi * axis;
  const Eigen::Matrix3d R = ExactExpmapToRotation(r);
  const Eigen::Vector3d back = RotationToExpmap(R);
  EXPECT_NEAR(back.norm(), kPi, 1e-9);
  EXPECT_TRUE(CompareMatrices(ExactExpmapToRotation(back), R, 1e-12));
  // Angles above pi come back as the equivalent one below pi.
  const Eigen::Vector3d big = (1.5 * kPi) * axis;
  EXPECT_TRUE(
      CompareMatrices(RotationToExpmap(ExactExpmapToRotation(big)), -(0.5 * kPi) * axis, kTol));
}

TEST(RotationTest, QuaternionConvention) {
  // R = exp(-[r]x) about z by +90 deg is Rz(-90 deg): q = (cos 45, 0, 0, -sin 45).
  const Eigen::Matrix3d R = ExactExpmapToRotation(Eigen::Vector3d(0, 0, kPi / 2));
  const Eigen::Quaterniond q = RotationToQuaternion(R);
  EXPECT_NEAR(q.w(), std::sqrt(0.5), kTol);
  EXPECT_NEAR(q.x(), 0.0, kTol);
  EXPECT_NEAR(q.y(), 0.0, kTol);
  EXPECT_NEAR(q.z(), -std::sqrt(0.5), kTol);
  // w >= 0 always, also for a rotation given by a quaternion with w < 0.
  const Eigen::Quaterniond neg(-0.5, 0.5, 0.5, 0.5);
  const Eigen::Quaterniond pos = RotationToQuaternion(QuaternionToRotation(neg));
  EXPECT_GE(pos.w(), 0.0);
  EXPECT_TRUE(CompareMatrices(pos.coeffs(), -neg.coeffs(), kTol));
  // Non-unit input is normalised.
  EXPECT_TRUE(CompareMatrices(QuaternionToRotation(Eigen::Quaterniond(2, 0, 0, 0)),
                              Eigen::Matrix3d::Identity(), kTol));
}

TEST(RotationTest, ExpmapToQuaternionDirect) {
  std::mt19937 gen(9);
  std::uniform_real_distribution<double> u(-2.5, 2.5);
  for (int i = 0; i < 1000; ++i) {
    const double scale = std::pow(10.0, -9.0 * (i % 4) / 3.0);  // 1 .. 1e-9
    const Eigen::Vector3d r = scale * Eigen::Vector3d(u(gen), u(gen), u(gen));
    const Eigen::Quaterniond q = ExpmapToQuaternion(r);
    EXPECT_NEAR(q.norm(), 1.0, kTol);
    EXPECT_GE(q.w(), 0.0);
    EXPECT_TRUE(
        CompareMatrices(q.coeffs(), RotationToQuaternion(ExactExpmapToRotation(r)).coeffs(), kTol));
  }
  // theta > pi: the same rotation as the angle 2 pi - theta about -axis, with w >= 0.
  const Eigen::Vector3d big(0, 0, 1.5 * kPi);
  const Eigen::Quaterniond q = ExpmapToQuaternion(big);
  EXPECT_GE(q.w(), 0.0);
  EXPECT_TRUE(CompareMatrices(QuaternionToRotation(q), ExactExpmapToRotation(big), kTol));
  EXPECT_EQ(ExpmapToQuaternion(Eigen::Vector3d::Zero()).w(), 1.0);
}

TEST(RotationTest, SixDLayoutAndGramSchmidt) {
  const Eigen::Matrix3d R = Rz(0.3) * Ry(-0.4) * Rx(1.2);
  const Vector6d v = RotationToSixD(R);
  Vector6d expected;
  expected << R(0, 0), R(0, 1), R(1, 0), R(1, 1), R(2, 0), R(2, 1);
  EXPECT_TRUE(CompareMatrices(v, expected, 0.0));
  EXPECT_TRUE(CompareMatrices(SixDToRotation(v), R, kTol));
  // Gram-Schmidt of a perturbed, scaled pair: c1 keeps its direction, c2 loses its c1 part.
  Vector6d noisy = 3.0 * v;
  noisy[1] += 0.2 * noisy[0];
  noisy[3] += 0.2 * noisy[2];
  noisy[5] += 0.2 * noisy[4];
  EXPECT_TRUE(CompareMatrices(SixDToRotation(noisy), R, kTol));
  // A hand example: c1 = (2, 0, 0), c2 = (1, 1, 0) gives the identity.
  Vector6d hand;
  hand << 2, 1, 0, 1, 0, 0;
  EXPECT_TRUE(CompareMatrices(SixDToRotation(hand), Eigen::Matrix3d::Identity(), kTol));
}

TEST(RotationTest, EulerZyxClosedForms) {
  const Eigen::Vector3d abg(0.4, -0.7, 2.5);
  const Eigen::Matrix3d R = EulerZyxToRotation(abg);
  EXPECT_TRUE(CompareMatrices(R, Rz(0.4) * Ry(-0.7) * Rx(2.5), kTol));
  EXPECT_TRUE(CompareMatrices(RotationToEulerZyx(R), abg, kTol));
  // The formulas of evaluation.md section 2 directly.
  EXPECT_NEAR(RotationToEulerZyx(R)[0], std::atan2(R(1, 0), R(0, 0)), kTol);
  EXPECT_NEAR(RotationToEulerZyx(R)[1], -std::asin(R(2, 0)), kTol);
  EXPECT_NEAR(RotationToEulerZyx(R)[2], std::atan2(R(2, 1), R(2, 2)), kTol);
  // One axis at a time, with the archive's sign: r = (a, 0, 0) is Rx(-a).
  EXPECT_TRUE(CompareMatrices(RotationToEulerZyx(ExactExpmapToRotation(Eigen::Vector3d(0.5, 0, 0))),
                              Eigen::Vector3d(0, 0, -0.5), kTol));
  EXPECT_TRUE(CompareMatrices(RotationToEulerZyx(ExactExpmapToRotation(Eigen::Vector3d(0, 0.5, 0))),
                              Eigen::Vector3d(0, -0.5, 0), kTol));
  EXPECT_TRUE(CompareMatrices(RotationToEulerZyx(ExactExpmapToRotation(Eigen::Vector3d(0, 0, 0.5))),
                              Eigen::Vector3d(-0.5, 0, 0), kTol));
}

TEST(RotationTest, EulerNearGimbalLock) {
  // beta at and near +-90 deg: the angles must rebuild R, and beta itself must be right.
  for (double sign : {1.0, -1.0}) {
    for (double offset : {0.0, 1e-12, 1e-9, 1e-7, 1e-5, 1e-3}) {
      const double beta = sign * (kPi / 2 - offset);
      const Eigen::Matrix3d R = EulerZyxToRotation(Eigen::Vector3d(0.8, beta, -0.3));
      const Eigen::Vector3d abg = RotationToEulerZyx(R);
      EXPECT_TRUE(abg.allFinite());
      EXPECT_TRUE(CompareMatrices(EulerZyxToRotation(abg), R, 1e-12))
          << "beta = " << beta << " got " << abg.transpose();
      EXPECT_NEAR(abg[1], beta, 1e-12) << offset;
      if (offset >= 1e-3) {
        // Away from the lock the angles themselves are unique.
        EXPECT_TRUE(CompareMatrices(abg, Eigen::Vector3d(0.8, beta, -0.3), 1e-10));
      }
    }
  }
  // Exactly at the lock gamma is 0 and alpha carries alpha - gamma (or alpha + gamma).
  const Eigen::Matrix3d R = Rz(0.8) * Ry(kPi / 2) * Rx(-0.3);
  const Eigen::Vector3d abg = RotationToEulerZyx(R);
  EXPECT_TRUE(CompareMatrices(EulerZyxToRotation(abg), R, 1e-12));
}

// Every conversion path between the five representations, on random rotations. Each path is
// checked against the starting matrix, so a wrong sign anywhere shows.
TEST(RotationTest, RoundTripsBetweenAllRepresentations) {
  enum Rep { kMatrix, kExp, kQuat, kSix, kEuler };
  auto to = [](Rep rep, const Eigen::Matrix3d& R) -> Eigen::VectorXd {
    switch (rep) {
      case kMatrix:
        return Eigen::Map<const Eigen::VectorXd>(R.data(), 9);
      case kExp:
        return RotationToExpmap(R);
      case kQuat: {
        const Eigen::Quaterniond q = RotationToQuaternion(R);
        return Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
      }
      case kSix:
        return RotationToSixD(R);
      case kEuler:
        return RotationToEulerZyx(R);
    }
    return {};
  };
  auto from = [](Rep rep, const Eigen::VectorXd& v) -> Eigen::Matrix3d {
    switch (rep) {
      case kMatrix:
        return Eigen::Map<const Eigen::Matrix3d>(v.data());
      case kExp:
        return ExactExpmapToRotation(v);
      case kQuat:
        return QuaternionToRotation(Eigen::Quaterniond(v[0], v[1], v[2], v[3]));
      case kSix:
        return SixDToRotation(v);
      case kEuler:
        return EulerZyxToRotation(v);
    }
    return {};
  };
  const std::vector<Eigen::Matrix3d> rotations = RandomRotations(500, 7);
  for (Rep a : {kMatrix, kExp, kQuat, kSix, kEuler}) {
    for (Rep b : {kMatrix, kExp, kQuat, kSix, kEuler}) {
      for (const Eigen::Matrix3d& R : rotations) {
        // R -> a -> R -> b -> R -> a: the final a-values must equal the first ones, and every
        // matrix on the way must equal R.
        const Eigen::VectorXd va = to(a, R);
        const Eigen::Matrix3d Ra = from(a, va);
        ASSERT_TRUE(CompareMatrices(Ra, R, 1e-12)) << a;
        ASSERT_TRUE(IsRotation(Ra));
        const Eigen::VectorXd vb = to(b, Ra);
        const Eigen::Matrix3d Rb = from(b, vb);
        ASSERT_TRUE(CompareMatrices(Rb, R, 1e-12)) << a << " -> " << b;
        ASSERT_TRUE(CompareMatrices(to(a, Rb), va, 1e-10)) << a << " -> " << b << " -> " << a;
      }
    }
  }
}

TEST(RotationTest, EncodeDecodeAllRepresentations) {
  for (Representation rep :
       {Representation::kExpmap, Representation::kQuaternion, Representation::kSixD}) {
    EXPECT_EQ(StringToRepresentation(RepresentationToString(rep)), rep);
    for (const Eigen::Matrix3d& R : RandomRotations(50, 11)) {
      double v[6] = {};
      EncodeRotation(rep, R, v);
      // Exp-maps decode with MA's eps, as the archive's values do.
      const double tol = rep == Representation::kExpmap ? kMaTol : kTol;
      EXPECT_TRUE(CompareMatrices(DecodeRotation(rep, v), R, tol));
    }
  }
  EXPECT_EQ(RepresentationSize(Representation::kExpmap), 3);
  EXPECT_EQ(RepresentationSize(Representation::kQuaternion), 4);
  EXPECT_EQ(RepresentationSize(Representation::kSixD), 6);
  EXPECT_THAT([] { StringToRepresentation("rot6"); },
              ::testing::ThrowsMessage<InputError>(::testing::HasSubstr("expmap, quaternion, 6d")));
}

}  // namespace
}  // namespace foresight
