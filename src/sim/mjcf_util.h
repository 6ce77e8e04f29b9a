// Private helpers for writing MJCF text: numbers with enough digits to round-trip the geometry.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdio>
#include <string>

namespace foresight::sim::internal {

/// 12 significant digits: exact to well below a micrometre at work-cell scale.
inline std::string Num(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.12g", v == 0.0 ? 0.0 : v);  // no "-0"
  return buffer;
}

inline std::string Vec(const Eigen::Vector3d& v) {
  return Num(v.x()) + " " + Num(v.y()) + " " + Num(v.z());
}

/// MJCF quat attribute text (w x y z).
inline std::string Quat(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  return Num(q.w()) + " " + Num(q.x()) + " " + Num(q.y()) + " " + Num(q.z());
}

inline std::string Quat(const Eigen::Matrix3d& R) { return Quat(Eigen::Quaterniond(R)); }

/// fromto attribute text of a segment.
inline std::string FromTo(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return Vec(a) + " " + Vec(b);
}

}  // namespace foresight::sim::internal
