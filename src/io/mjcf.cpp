#include "tripod/io/mjcf.hpp"

#include <charconv>
#include <cmath>
#include <sstream>

#include "tripod/kinematics.hpp"

namespace tripod {

namespace {

// the shortest text that reads back as the same double (MuJoCo keeps doubles: nothing is lost)
std::string num(double v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

std::string vec(double a, double b, double c) { return num(a) + " " + num(b) + " " + num(c); }
std::string vec(const Vec3& v) { return vec(v.x(), v.y(), v.z()); }

// an attribute's value: the five characters XML reserves, and no control characters
std::string attr(const std::string& s) {
  std::string o;
  for (const char ch : s) {
    switch (ch) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default: o += static_cast<unsigned char>(ch) < 0x20 ? ' ' : ch;
    }
  }
  return o;
}

// a comment's text: "--" may not occur in it
std::string comment(const std::string& s) {
  std::string o;
  for (const char ch : s) {
    if (ch == '-' && !o.empty() && o.back() == '-') o += ' ';
    o += static_cast<unsigned char>(ch) < 0x20 ? ' ' : ch;
  }
  if (!o.empty() && o.back() == '-') o += ' ';
  return o;
}

}  // namespace

Outcome<std::string> mjcf_model(const Robot& r, double payload) {
  if (auto m = check_payload(payload); !m) return m.error();
  const RobotSpec& s = r.spec;
  const double m = s.m + payload;
  if (!std::isfinite(m))
    return Error{Error::Code::invalid_argument, "payload: the mass at M, m + payload, is not finite"};
  const double OA = s.OA, I_A = s.m_A * OA * OA;

  // The base is a rigid body on one hinge: only its first and second moments about the axis enter,
  // m r (gravity's moment) and m r^2 + I_c (the hinge's inertia; I_c about the centre of mass, along
  // x). MuJoCo needs I_c > 0, so the mass sits a little inside A and is a little larger, with the same
  // two moments as m_A at A: r = OA (1 - eps), m = m_A / (1 - eps), I_c = eps m_A OA^2, exactly
  // m r = m_A OA and m r^2 + I_c = m_A OA^2. The moments about y and z never enter (the body turns
  // about x alone); they are given as I_c too.
  constexpr double eps = 1e-9;
  const double r_A = OA * (1 - eps), m_base = s.m_A / (1 - eps), I_c = eps * I_A;
  // The gripper moves on three slide joints and never turns: its rotational inertia never enters.
  // MuJoCo needs one: that of a solid sphere of radius 1 cm.
  const double I_M = 0.4 * m * 0.01 * 0.01;

  const Vec3 B = p_OB(r), C = p_OC(r), D = p_OD(r);
  const Range& phi = r.phi_range;
  std::ostringstream x;
  x << "<mujoco model=\"" << attr("tripod " + s.name) << "\">\n"
    << "  <!-- The manipulator-tripod " << comment(s.name) << " as eq. 3 models it (tripod, docs/model.md,\n"
    << "       \"Export to MuJoCo\"). World frame = the tripod frame O: x along the base's tilt axis, z up.\n"
    << "       qpos = (x, y, z, phi): the gripper point M = (x, y, z), the base's tilt phi about x.\n"
    << "       Mass at M: m + payload = " << num(s.m) << " + " << num(payload) << " kg; at the hinge A of link 1: m_A = "
    << num(s.m_A) << " kg (as a body of the\n"
    << "       same moments about the axis). Links massless: tendons link1..link4, their length the link's;\n"
    << "       actuators F1..F4 the link forces [N], ctrl = F, F > 0 extending the link. No contacts, damping,\n"
    << "       armature or limits: the ranges below are written for information, with limited=\"false\". -->\n"
    << "  <compiler angle=\"radian\" inertiafromgeom=\"false\"/>\n"
    << "  <option timestep=\"0.001\" gravity=\"" << vec(0, 0, -s.gravity)
    << "\" integrator=\"RK4\" wind=\"0 0 0\" density=\"0\" viscosity=\"0\">\n"
    << "    <flag contact=\"disable\"/>\n"
    << "  </option>\n"
    << "  <default>\n"
    << "    <joint damping=\"0\" armature=\"0\" frictionloss=\"0\" stiffness=\"0\" limited=\"false\"/>\n"
    << "    <geom contype=\"0\" conaffinity=\"0\" group=\"1\"/>\n"
    << "    <site size=\"0.01\" group=\"2\"/>\n"
    << "  </default>\n"
    << "  <worldbody>\n"
    // the gripper's body before the base's: MuJoCo numbers the joints in tree order, so that qpos is
    // (x, y, z, phi)
    << "    <site name=\"B\" pos=\"" << vec(B) << "\"/>\n"
    << "    <site name=\"C\" pos=\"" << vec(C) << "\"/>\n"
    << "    <site name=\"D\" pos=\"" << vec(D) << "\"/>\n"
    << "    <geom name=\"tilt_axis\" type=\"capsule\" size=\"0.02\" fromto=\"" << vec(B) << " " << vec(C)
    << "\" rgba=\"0.5 0.5 0.5 1\"/>\n"
    << "    <geom name=\"hinge_D\" type=\"sphere\" size=\"0.03\" pos=\"" << vec(D) << "\" rgba=\"0.5 0.5 0.5 1\"/>\n"
    << "    <body name=\"gripper\" pos=\"0 0 0\">\n"
    << "      <joint name=\"x\" type=\"slide\" pos=\"0 0 0\" axis=\"1 0 0\"/>\n"
    << "      <joint name=\"y\" type=\"slide\" pos=\"0 0 0\" axis=\"0 1 0\"/>\n"
    << "      <joint name=\"z\" type=\"slide\" pos=\"0 0 0\" axis=\"0 0 1\"/>\n"
    << "      <inertial pos=\"0 0 0\" mass=\"" << num(m) << "\" diaginertia=\"" << vec(I_M, I_M, I_M) << "\"/>\n"
    << "      <site name=\"M\" pos=\"0 0 0\"/>\n"
    << "      <geom name=\"gripper_ball\" type=\"sphere\" size=\"0.04\" rgba=\"0.8 0.3 0.2 1\"/>\n"
    << "    </body>\n"
    << "    <body name=\"base\" pos=\"0 0 0\">\n"
    << "      <joint name=\"phi\" type=\"hinge\" pos=\"0 0 0\" axis=\"1 0 0\" range=\"" << num(phi.min) << " "
    << num(phi.max) << "\"/>\n"
    << "      <inertial pos=\"" << vec(0, 0, r_A) << "\" mass=\"" << num(m_base) << "\" diaginertia=\""
    << vec(I_c, I_c, I_c) << "\"/>\n"
    << "      <site name=\"A\" pos=\"" << vec(0, 0, OA) << "\"/>\n"
    << "      <geom name=\"base_arm\" type=\"capsule\" size=\"0.015\" fromto=\"0 0 0 " << vec(0, 0, OA)
    << "\" rgba=\"0.3 0.4 0.6 1\"/>\n"
    << "    </body>\n"
    << "  </worldbody>\n"
    << "  <tendon>\n";
  const char* ends[4][2] = {{"A", "M"}, {"B", "M"}, {"C", "M"}, {"D", "A"}};
  for (int i = 0; i < 4; ++i) {
    const Range& l = s.length[i];
    x << "    <spatial name=\"link" << i + 1 << "\" limited=\"false\" range=\"" << num(l.min) << " " << num(l.max)
      << "\" stiffness=\"0\" damping=\"0\" frictionloss=\"0\" width=\"0.01\">\n"
      << "      <site site=\"" << ends[i][0] << "\"/>\n"
      << "      <site site=\"" << ends[i][1] << "\"/>\n"
      << "    </spatial>\n";
  }
  x << "  </tendon>\n"
    << "  <actuator>\n";
  for (int i = 0; i < 4; ++i)
    x << "    <motor name=\"F" << i + 1 << "\" tendon=\"link" << i + 1
      << "\" gear=\"1\" ctrllimited=\"false\" forcelimited=\"false\" forcerange=\"" << num(-s.force_max) << " "
      << num(s.force_max) << "\"/>\n";
  x << "  </actuator>\n"
    << "</mujoco>\n";
  return x.str();
}

}  // namespace tripod
