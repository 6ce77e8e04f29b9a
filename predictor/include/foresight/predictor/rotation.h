// Rotation representations and conversions (evaluation.md section 2), with the archive's sign
// convention: the exp-map r of a joint gives its local rotation R = exp(-[r]x), i.e. the
// Rodrigues matrix of r, transposed.
//
// Representations: exponential map (3), unit quaternion (4, w x y z), 6D (the first two columns
// of R, stored row-major from the 3x2 block: (R00, R01, R10, R11, R20, R21)), rotation matrix,
// intrinsic Z-Y-X Euler angles (alpha, beta, gamma) with R = Rz(alpha) Ry(beta) Rx(gamma).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <string_view>

namespace foresight {

using Vector6d = Eigen::Matrix<double, 6, 1>;

/// The model's per-joint rotation encoding.
enum class Representation { kExpmap, kQuaternion, kSixD };
/// "expmap", "quaternion", "6d".
std::string RepresentationToString(Representation rep);
/// Inverse of RepresentationToString. @throws InputError naming the accepted values.
Representation StringToRepresentation(std::string_view name);
/// Values per joint: 3, 4 or 6.
int RepresentationSize(Representation rep);

/// R = Rodrigues(r)^T with theta = |r|, K = [r / (theta + eps)]x, eps = float32 machine epsilon
/// (MA expmap2rotmat, then transposed for the archive convention). This is the map the reference
/// pipeline used: the fixtures' normalisation statistics (gp_p1_group.json norm_mean, norm_std)
/// come out of it to the last digit. The eps makes R orthonormal only to about 1e-7 (and
/// shrinks angles below ~1e-6 rad), which is why the bone lengths of evaluation.md 4 agree with
/// the offsets to 4e-5 mm; use ExactExpmapToRotation where exactness matters more than
/// matching the references.
Eigen::Matrix3d ExpmapToRotation(const Eigen::Vector3d& r);
/// exp(-[r]x) without the eps: orthonormal to rounding, Taylor series below theta = 1e-6 rad.
/// Differs from ExpmapToRotation by at most ~1.2e-7 per entry.
Eigen::Matrix3d ExactExpmapToRotation(const Eigen::Vector3d& r);
/// Inverse of ExactExpmapToRotation: the r with |r| in [0, pi] such that
/// ExactExpmapToRotation(r) = R (via the quaternion, so accurate at theta = 0 and near pi).
Eigen::Vector3d RotationToExpmap(const Eigen::Matrix3d& R);

/// The unit quaternion of exp(-[r]x), exactly: (cos(theta/2), -sin(theta/2) r/theta), sign
/// flipped if needed so that w >= 0 (theta > pi). Series below theta = 1e-6 rad.
Eigen::Quaterniond ExpmapToQuaternion(const Eigen::Vector3d& r);

/// Unit quaternion (w, x, y, z as Eigen stores it internally) of R, with w >= 0.
Eigen::Quaterniond RotationToQuaternion(const Eigen::Matrix3d& R);
Eigen::Matrix3d QuaternionToRotation(const Eigen::Quaterniond& q);

/// v = (R00, R01, R10, R11, R20, R21).
Vector6d RotationToSixD(const Eigen::Matrix3d& R);
/// Gram-Schmidt back (roma special_gramschmidt): b1 = c1/|c1|, b2 = normalise(c2 - (b1.c2) b1),
/// b3 = b1 x b2, R = [b1 b2 b3]. Works for any v whose two columns are not parallel.
Eigen::Matrix3d SixDToRotation(const Vector6d& v);

/// Intrinsic ZYX: (alpha, beta, gamma) = (atan2(R10, R00), -asin(R20), atan2(R21, R22)).
Eigen::Vector3d RotationToEulerZyx(const Eigen::Matrix3d& R);
/// R = Rz(alpha) Ry(beta) Rx(gamma).
Eigen::Matrix3d EulerZyxToRotation(const Eigen::Vector3d& alpha_beta_gamma);

/// Encodes R in rep into out (RepresentationSize(rep) values).
void EncodeRotation(Representation rep, const Eigen::Matrix3d& R, double* out);
/// Decodes RepresentationSize(rep) values into a rotation (ExpmapToRotation for exp-maps, as the
/// archive's own values are decoded; normalising quaternions; Gram-Schmidt for 6D).
Eigen::Matrix3d DecodeRotation(Representation rep, const double* values);

}  // namespace foresight
