// Panda facts, our modified-DH forward kinematics and the generated capsule MJCF.
#include "foresight/sim/panda.h"

#include <cmath>
#include <numbers>
#include <sstream>

#include "mjcf_util.h"

namespace foresight::sim {
namespace {

using Eigen::Isometry3d;
using Eigen::Vector3d;
using internal::FromTo;
using internal::Num;
using internal::Quat;
using internal::Vec;

constexpr double kPi = std::numbers::pi;

PandaFacts MakePandaFacts() {
  PandaFacts f;
  //         a_{i-1}   d_i    alpha_{i-1}
  f.dh[0] = {0.0, 0.333, 0.0};
  f.dh[1] = {0.0, 0.0, -kPi / 2};
  f.dh[2] = {0.0, 0.316, kPi / 2};
  f.dh[3] = {0.0825, 0.0, kPi / 2};
  f.dh[4] = {-0.0825, 0.384, -kPi / 2};
  f.dh[5] = {0.0, 0.0, kPi / 2};
  f.dh[6] = {0.088, 0.0, kPi / 2};
  f.flange = {0.0, 0.107, 0.0};
  f.q_min << -2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973;
  f.q_max << 2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973;
  f.dq_max << 2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61;
  f.ddq_max << 15, 7.5, 10, 12.5, 15, 20, 20;
  f.tau_max << 87, 87, 87, 87, 12, 12, 12;
  f.link_mass << 4.97, 0.65, 3.23, 3.59, 1.23, 1.67, 0.74;
  // Franka's documented "ready" pose: elbow up, hand pointing down.
  f.q_ready << 0.0, -kPi / 4, 0.0, -3 * kPi / 4, 0.0, kPi / 2, kPi / 4;
  return f;
}

std::vector<RobotCapsule> MakePandaCapsules() {
  // Segments follow the DH geometry (frames in panda.h): the upper arm runs along -y of L2 and
  // -z of L3 (O2 -> O3 is 0.316 m), the elbow offset along x of L3 / -x of L4, the forearm
  // along +y of L4 and -z of L5 (0.384 m), the wrist offset along x of L6, the flange along z7.
  return {
      {"link0", 0, Vector3d(0, 0, 0.0), Vector3d(0, 0, 0.14), 0.08},
      {"link1", 1, Vector3d(0, 0, -0.193), Vector3d(0, 0, 0.0), 0.075},
      {"link2", 2, Vector3d(0, 0, 0), Vector3d(0, -0.16, 0), 0.075},
      {"link3_a", 3, Vector3d(0, 0, -0.156), Vector3d(0, 0, 0), 0.07},
      {"link3_b", 3, Vector3d(0, 0, 0), Vector3d(0.0825, 0, 0), 0.07},
      {"link4_a", 4, Vector3d(0, 0, 0), Vector3d(-0.0825, 0, 0), 0.07},
      {"link4_b", 4, Vector3d(-0.0825, 0, 0), Vector3d(-0.0825, 0.2, 0), 0.065},
      {"link5", 5, Vector3d(0, 0, -0.184), Vector3d(0, 0, 0), 0.065},
      {"link6", 6, Vector3d(0, 0, 0), Vector3d(0.088, 0, 0), 0.065},
      {"link7", 7, Vector3d(0, 0, 0), Vector3d(0, 0, 0.09), 0.06},
      {"hand", 8, Vector3d(0, -0.07, 0.055), Vector3d(0, 0.07, 0.055), 0.04},
      {"fingers", 8, Vector3d(0, 0, 0.04), Vector3d(0, 0, 0.1), 0.025},
  };
}

/// RotX(alpha) TransX(a) TransZ(d): the fixed part of a modified-DH row (RotZ(q) follows).
Isometry3d DhFixed(const DhRow& row) {
  Isometry3d X = Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(row.alpha, Vector3d::UnitX()).toRotationMatrix();
  X.translation() = X.linear() * Vector3d(row.a, 0, row.d);
  return X;
}

double CapsuleVolume(const RobotCapsule& c) {
  const double r = c.radius;
  return kPi * r * r * ((c.p1_L - c.p0_L).norm() + 4.0 / 3.0 * r);
}

}  // namespace

const PandaFacts& Panda() {
  static const PandaFacts facts = MakePandaFacts();
  return facts;
}

const std::vector<RobotCapsule>& PandaCapsules() {
  static const std::vector<RobotCapsule> capsules = MakePandaCapsules();
  return capsules;
}

std::string PandaLinkName(int link) {
  if (link == kPandaNumLinkFrames - 1) return "hand";
  return "link" + std::to_string(link);
}

std::array<Isometry3d, kPandaNumLinkFrames> CalcPandaLinkPoses(const PandaVector& q) {
  const PandaFacts& f = Panda();
  std::array<Isometry3d, kPandaNumLinkFrames> X_RL;
  X_RL[0] = Isometry3d::Identity();
  for (int i = 0; i < kPandaNumJoints; ++i) {
    const DhRow& row = f.dh[i];
    // RotX(alpha) TransX(a) RotZ(q) TransZ(d), written out as in Craig.
    Isometry3d X = Isometry3d::Identity();
    X.rotate(Eigen::AngleAxisd(row.alpha, Vector3d::UnitX()));
    X.translate(Vector3d(row.a, 0, 0));
    X.rotate(Eigen::AngleAxisd(q[i], Vector3d::UnitZ()));
    X.translate(Vector3d(0, 0, row.d));
    X_RL[i + 1] = X_RL[i] * X;
  }
  Isometry3d X_LF = DhFixed(f.flange);
  X_LF.rotate(Eigen::AngleAxisd(f.hand_yaw, Vector3d::UnitZ()));
  X_RL[8] = X_RL[7] * X_LF;
  return X_RL;
}

Isometry3d CalcPandaFlangePose(const PandaVector& q) {
  return CalcPandaLinkPoses(q)[7] * DhFixed(Panda().flange);
}

Vector3d CalcPandaTcpPosition(const PandaVector& q) {
  return CalcPandaLinkPoses(q)[8] * Vector3d(0, 0, Panda().tcp_offset);
}

bool PandaMjcfOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& message) {
    if (error != nullptr) *error = "PandaMjcfOptions::" + message;
    return false;
  };
  if (!((kp.array() > 0).all())) return fail("kp has a value <= 0; must be > 0");
  if (!((kv.array() >= 0).all())) return fail("kv has a value < 0; must be >= 0");
  if (!(damping >= 0)) return fail("damping = " + Num(damping) + "; must be >= 0");
  if (!(armature >= 0)) return fail("armature = " + Num(armature) + "; must be >= 0");
  return true;
}

std::string MakePandaBodyMjcf(const Vector3d& p_WR, double yaw_WR,
                              const PandaMjcfOptions& options) {
  const PandaFacts& f = Panda();
  const auto& capsules = PandaCapsules();
  std::ostringstream out;
  auto geoms_of = [&](int link, const std::string& indent) {
    double volume = 0;
    for (const auto& c : capsules) {
      if (c.link == link) volume += CapsuleVolume(c);
    }
    const double mass = link == 0   ? 4.0  // fixed base: never moves, mass only for completeness
                        : link == 8 ? f.hand_mass
                                    : f.link_mass[link - 1];
    for (const auto& c : capsules) {
      if (c.link != link) continue;
      out << indent << "<geom name=\"panda_" << c.name << "\" type=\"capsule\" fromto=\""
          << FromTo(c.p0_L, c.p1_L) << "\" size=\"" << Num(c.radius) << "\" mass=\""
          << Num(mass * CapsuleVolume(c) / volume) << "\" contype=\"" << options.contype
          << "\" conaffinity=\"" << options.conaffinity << "\" rgba=\"" << options.rgba
          << "\" group=\"1\"/>\n";
    }
  };
  const Eigen::Quaterniond q_WR(Eigen::AngleAxisd(yaw_WR, Vector3d::UnitZ()));
  out << "<body name=\"panda_link0\" pos=\"" << Vec(p_WR) << "\" quat=\"" << Quat(q_WR) << "\">\n";
  geoms_of(0, "  ");
  std::string indent = "  ";
  for (int i = 0; i < kPandaNumJoints; ++i) {
    const Isometry3d X = DhFixed(f.dh[i]);
    out << indent << "<body name=\"panda_link" << i + 1 << "\" pos=\"" << Vec(X.translation())
        << "\" quat=\"" << Quat(Eigen::Matrix3d(X.linear())) << "\">\n";
    out << indent << "  <joint name=\"panda_joint" << i + 1
        << "\" type=\"hinge\" axis=\"0 0 1\" range=\"" << Num(f.q_min[i]) << " " << Num(f.q_max[i])
        << "\" damping=\"" << Num(options.damping) << "\" armature=\"" << Num(options.armature)
        << "\"/>\n";
    geoms_of(i + 1, indent + "  ");
    indent += "  ";
  }
  Isometry3d X_LE = DhFixed(f.flange);
  X_LE.rotate(Eigen::AngleAxisd(f.hand_yaw, Vector3d::UnitZ()));
  out << indent << "<body name=\"panda_hand\" pos=\"" << Vec(X_LE.translation()) << "\" quat=\""
      << Quat(Eigen::Matrix3d(X_LE.linear())) << "\">\n";
  geoms_of(8, indent + "  ");
  out << indent << "  <site name=\"panda_tcp\" pos=\"0 0 " << Num(f.tcp_offset)
      << "\" size=\"0.01\" rgba=\"1 0.3 0.1 1\" group=\"2\"/>\n";
  out << indent << "</body>\n";
  for (int i = kPandaNumJoints; i >= 0; --i) {
    indent.resize(2 * i);
    out << indent << "</body>\n";
  }
  return out.str();
}

std::string MakePandaActuatorMjcf(const PandaMjcfOptions& options) {
  const PandaFacts& f = Panda();
  std::ostringstream out;
  for (int i = 0; i < kPandaNumJoints; ++i) {
    const std::string range = Num(-f.tau_max[i]) + " " + Num(f.tau_max[i]);
    out << "<position name=\"panda_pos" << i + 1 << "\" joint=\"panda_joint" << i + 1 << "\" kp=\""
        << Num(options.kp[i]) << "\" ctrlrange=\"" << Num(f.q_min[i]) << " " << Num(f.q_max[i])
        << "\" forcerange=\"" << range << "\"/>\n";
  }
  for (int i = 0; i < kPandaNumJoints; ++i) {
    out << "<velocity name=\"panda_vel" << i + 1 << "\" joint=\"panda_joint" << i + 1 << "\" kv=\""
        << Num(options.kv[i]) << "\" ctrlrange=\"" << Num(-f.dq_max[i]) << " " << Num(f.dq_max[i])
        << "\"/>\n";
  }
  return out.str();
}

}  // namespace foresight::sim
