// Implementation of foresight/predictor/rotation.h.
//
// Sign convention (evaluation.md section 2): an archive exp-map r gives R = exp(-[r]x). Its unit
// quaternion is therefore q = (cos(theta/2), -sin(theta/2) r/theta).
#include "foresight/predictor/rotation.h"

#include <algorithm>
#include <cmath>

#include "foresight/predictor/error.h"

namespace foresight {

std::string RepresentationToString(Representation rep) {
  switch (rep) {
    case Representation::kExpmap:
      return "expmap";
    case Representation::kQuaternion:
      return "quaternion";
    case Representation::kSixD:
      return "6d";
  }
  FORESIGHT_DEMAND(false);
  return "";
}

Representation StringToRepresentation(std::string_view name) {
  if (name == "expmap") return Representation::kExpmap;
  if (name == "quaternion") return Representation::kQuaternion;
  if (name == "6d") return Representation::kSixD;
  throw InputError("unknown representation '" + std::string(name) +
                   "'; expected one of: expmap, quaternion, 6d");
}

int RepresentationSize(Representation rep) {
  switch (rep) {
    case Representation::kExpmap:
      return 3;
    case Representation::kQuaternion:
      return 4;
    case Representation::kSixD:
      return 6;
  }
  FORESIGHT_DEMAND(false);
  return 0;
}

Eigen::Matrix3d ExactExpmapToRotation(const Eigen::Vector3d& r) {
  // R = I - a [r]x + b [r]x^2 with a = sin(theta)/theta, b = (1 - cos(theta))/theta^2, i.e. the
  // transpose of Rodrigues(r). b is written as 2 sin^2(theta/2)/theta^2 so that it has no
  // cancellation; below 1e-6 rad both use their Taylor series (the error is O(theta^4) ~ 1e-24).
  const double theta2 = r.squaredNorm();
  const double theta = std::sqrt(theta2);
  double a, b;
  if (theta < 1e-6) {
    a = 1.0 - theta2 / 6.0;
    b = 0.5 - theta2 / 24.0;
  } else {
    a = std::sin(theta) / theta;
    const double s = std::sin(0.5 * theta) / theta;
    b = 2.0 * s * s;
  }
  Eigen::Matrix3d K;
  K << 0.0, -r.z(), r.y(),  //
      r.z(), 0.0, -r.x(),   //
      -r.y(), r.x(), 0.0;
  return Eigen::Matrix3d::Identity() - a * K + b * (K * K);
}

Eigen::Matrix3d ExpmapToRotation(const Eigen::Vector3d& r) {
  // MA expmap2rotmat, term by term (the float32 eps is what makes it match the references):
  // R_MA = I + sin(theta) K + (1 - cos(theta)) K^2 with K = [r / (theta + eps)]x; R = R_MA^T.
  constexpr double kEps = 1.1920928955078125e-07;  // np.finfo(np.float32).eps
  const double theta = r.norm();
  const Eigen::Vector3d k = r / (theta + kEps);
  Eigen::Matrix3d K;
  K << 0.0, -k.z(), k.y(),  //
      k.z(), 0.0, -k.x(),   //
      -k.y(), k.x(), 0.0;
  const Eigen::Matrix3d R_ma =
      Eigen::Matrix3d::Identity() + std::sin(theta) * K + (1.0 - std::cos(theta)) * (K * K);
  return R_ma.transpose();
}

Eigen::Vector3d RotationToExpmap(const Eigen::Matrix3d& R) {
  // Through the quaternion (Shepperd's method in Eigen): accurate at theta = 0 and theta = pi,
  // where the matrix logarithm from the trace and the skew part loses all precision.
  const Eigen::Quaterniond q = RotationToQuaternion(R);  // w >= 0, so theta in [0, pi]
  const double n = q.vec().norm();
  const double w = q.w();
  if (n < 1e-8) {
    // theta = 2 atan2(n, w) ~ 2 n / w; the relative error of this is n^2 / 3 < 4e-17.
    return -2.0 / w * q.vec();
  }
  const double theta = 2.0 * std::atan2(n, w);
  return -(theta / n) * q.vec();
}

Eigen::Quaterniond ExpmapToQuaternion(const Eigen::Vector3d& r) {
  const double theta2 = r.squaredNorm();
  const double theta = std::sqrt(theta2);
  // sin(theta/2)/theta, with its series (error O(theta^4) < 1e-24) near 0.
  const double s = theta < 1e-6 ? 0.5 - theta2 / 48.0 : std::sin(0.5 * theta) / theta;
  Eigen::Quaterniond q;
  q.w() = std::cos(0.5 * theta);
  q.vec() = -s * r;
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

Eigen::Quaterniond RotationToQuaternion(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

Eigen::Matrix3d QuaternionToRotation(const Eigen::Quaterniond& q) {
  return q.normalized().toRotationMatrix();
}

Vector6d RotationToSixD(const Eigen::Matrix3d& R) {
  Vector6d v;
  v << R(0, 0), R(0, 1), R(1, 0), R(1, 1), R(2, 0), R(2, 1);
  return v;
}

Eigen::Matrix3d SixDToRotation(const Vector6d& v) {
  const Eigen::Vector3d c1(v[0], v[2], v[4]);
  const Eigen::Vector3d c2(v[1], v[3], v[5]);
  const Eigen::Vector3d b1 = c1.normalized();
  const Eigen::Vector3d b2 = (c2 - b1.dot(c2) * b1).normalized();
  Eigen::Matrix3d R;
  R.col(0) = b1;
  R.col(1) = b2;
  R.col(2) = b1.cross(b2);
  return R;
}

Eigen::Vector3d RotationToEulerZyx(const Eigen::Matrix3d& R) {
  // R = Rz(alpha) Ry(beta) Rx(gamma):
  //   [ ca cb, ca sb sg - sa cg, ca sb cg + sa sg ]
  //   [ sa cb, sa sb sg + ca cg, sa sb cg - ca sg ]
  //   [ -sb,   cb sg,            cb cg            ]
  // beta = -asin(R20) and gamma = atan2(R21, R22) as in evaluation.md section 2, with beta taken
  // as atan2(-R20, cb), cb = |(R00, R10)| = cos(beta): the same angle, but asin loses half the
  // digits near +-90 deg. Away from gimbal lock alpha = atan2(R10, R00); near it (cb -> 0) R10
  // and R00 are rounding noise, so alpha is taken instead from Rz(alpha) Ry(beta) =
  // R Rx(gamma)^T, whose column 1 is (-sa, ca, 0): the same angle away from the lock, and near it
  // the one that reproduces R with the gamma found (at the lock itself gamma = atan2(0, 0) = 0).
  const double cb = std::hypot(R(0, 0), R(1, 0));
  const double beta = std::atan2(-R(2, 0), cb);
  const double gamma = std::atan2(R(2, 1), R(2, 2));
  double alpha;
  if (cb > 0.1) {  // rounding error of atan2(R10, R00) ~ 1e-16 / cb
    alpha = std::atan2(R(1, 0), R(0, 0));
  } else {
    const double cg = std::cos(gamma), sg = std::sin(gamma);
    alpha = std::atan2(sg * R(0, 2) - cg * R(0, 1), cg * R(1, 1) - sg * R(1, 2));
  }
  return Eigen::Vector3d(alpha, beta, gamma);
}

Eigen::Matrix3d EulerZyxToRotation(const Eigen::Vector3d& alpha_beta_gamma) {
  return (Eigen::AngleAxisd(alpha_beta_gamma[0], Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(alpha_beta_gamma[1], Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(alpha_beta_gamma[2], Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

void EncodeRotation(Representation rep, const Eigen::Matrix3d& R, double* out) {
  FORESIGHT_THROW_UNLESS(out != nullptr);
  switch (rep) {
    case Representation::kExpmap: {
      const Eigen::Vector3d r = RotationToExpmap(R);
      std::copy(r.data(), r.data() + 3, out);
      return;
    }
    case Representation::kQuaternion: {
      const Eigen::Quaterniond q = RotationToQuaternion(R);
      out[0] = q.w();
      out[1] = q.x();
      out[2] = q.y();
      out[3] = q.z();
      return;
    }
    case Representation::kSixD: {
      const Vector6d v = RotationToSixD(R);
      std::copy(v.data(), v.data() + 6, out);
      return;
    }
  }
  FORESIGHT_DEMAND(false);
}

Eigen::Matrix3d DecodeRotation(Representation rep, const double* values) {
  FORESIGHT_THROW_UNLESS(values != nullptr);
  switch (rep) {
    case Representation::kExpmap:
      return ExpmapToRotation(Eigen::Vector3d(values[0], values[1], values[2]));
    case Representation::kQuaternion:
      return QuaternionToRotation(Eigen::Quaterniond(values[0], values[1], values[2], values[3]));
    case Representation::kSixD:
      return SixDToRotation(Eigen::Map<const Vector6d>(values));
  }
  FORESIGHT_DEMAND(false);
  return Eigen::Matrix3d::Identity();
}

}  // namespace foresight
