#include "tripod/limits.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace tripod {

namespace {

// a tripod-frame direction in base coordinates (x, u, v)
Vec3 to_base(const Vec3& w, double s, double c) {
  return Vec3(w.x(), w.y() * c + w.z() * s, -w.y() * s + w.z() * c);
}

}  // namespace

std::array<double, kHingeCount> hinge_cosines(const Robot& r, const Pose& q) {
  const double s = std::sin(q.phi), c = std::cos(q.phi);
  const Vec3& M = q.p_OM;
  const Vec3 A(0, -r.spec.OA * s, r.spec.OA * c);  // p_OA, from the same sine and cosine
  // the links' vectors; a direction's cosine with an axis is the vector's over its length (0 for a link
  // of no length, as a zero vector's direction is taken to be)
  const Vec3 vA = M - A, vB = M - p_OB(r), vC = M - p_OC(r), vD = A - p_OD(r);
  std::array<double, kHingeCount> cs{};
  auto cosine = [&](HingeId h, const Vec3& v_base_or_tripod, double length) {
    cs[static_cast<int>(h)] = length > 0 ? r.hinge(h).axis.dot(v_base_or_tripod) / length : 0.0;
  };
  const double lD = vD.norm();
  cosine(HingeId::A, to_base(vA, s, c), vA.norm());
  cosine(HingeId::B, to_base(vB, s, c), vB.norm());
  cosine(HingeId::C, to_base(vC, s, c), vC.norm());
  cosine(HingeId::D, vD, lD);
  cosine(HingeId::A4, to_base(-vD, s, c), lD);
  return cs;
}

std::array<double, kHingeCount> hinge_cosines(const Robot& r, const LinkFrame& f) {
  std::array<double, kHingeCount> cs{};
  auto cosine = [&](HingeId h, const Vec3& dir) { cs[static_cast<int>(h)] = r.hinge(h).axis.dot(dir); };
  cosine(HingeId::A, to_base(f.e[0], f.s, f.c));
  cosine(HingeId::B, to_base(f.e[1], f.s, f.c));
  cosine(HingeId::C, to_base(f.e[2], f.s, f.c));
  cosine(HingeId::D, f.e[3]);
  cosine(HingeId::A4, to_base(-f.e[3], f.s, f.c));
  return cs;
}

std::array<double, kHingeCount> hinge_angles(const Robot& r, const Pose& q) {
  auto cs = hinge_cosines(r, q);
  std::array<double, kHingeCount> a{};
  for (int i = 0; i < kHingeCount; ++i) a[i] = std::acos(std::clamp(cs[i], -1.0, 1.0));
  return a;
}

std::vector<Violation> check_limits(const Robot& r, const Pose& q) {
  return check_limits(r, q, inverse_kinematics(r, q));
}

std::vector<Violation> check_limits(const Robot& r, const Pose& q, const Lengths& l) {
  std::vector<Violation> out = r.spec.hinge_limits ? check_limits(r, l, hinge_cosines(r, q)) : check_limits(r, l, {});
  // the assembly: M on the side of the base's plane the machine is built for (u, its distance along
  // the base's forward axis, >= 0 on the working branch); the lengths alone cannot tell
  const double u = q.p_OM.y() * std::cos(q.phi) + q.p_OM.z() * std::sin(q.phi);
  const double past = r.spec.assembly == Branch::working ? -u : u;
  if (past > 0) out.push_back({Violation::Kind::assembly, 0, HingeId::A, u, 0.0, past, std::nullopt});
  return out;
}

std::vector<Violation> check_limits(const Robot& r, const Lengths& l, const std::array<double, kHingeCount>& cs) {
  std::vector<Violation> out;
  for (int i = 0; i < 4; ++i) {
    const Range& rg = r.spec.length[i];
    if (l[i] < rg.min) out.push_back({Violation::Kind::too_short, i + 1, HingeId::A, l[i], rg.min, rg.min - l[i], std::nullopt});
    if (l[i] > rg.max) out.push_back({Violation::Kind::too_long, i + 1, HingeId::A, l[i], rg.max, l[i] - rg.max, std::nullopt});
  }
  if (!r.spec.hinge_limits) return out;
  for (int i = 0; i < kHingeCount; ++i) {
    const auto h = static_cast<HingeId>(i);
    if (!r.hinge_active(h)) continue;
    // the decision compares cosines, as the service area does; the amount is an angle
    if (cs[i] < r.hinge(h).cos_half_angle) {
      const double ang = std::acos(std::clamp(cs[i], -1.0, 1.0));
      out.push_back({Violation::Kind::hinge, hinge_link(h), h, ang, r.hinge(h).half_angle,
                     std::max(ang - r.hinge(h).half_angle, 0.0), std::nullopt});
    }
  }
  return out;
}

const char* kind_name(Violation::Kind k) {
  switch (k) {
    case Violation::Kind::too_short: return "too_short";
    case Violation::Kind::too_long: return "too_long";
    case Violation::Kind::hinge: return "hinge";
    case Violation::Kind::speed: return "speed";
    case Violation::Kind::force: return "force";
    case Violation::Kind::pose: return "pose";
    case Violation::Kind::assembly: return "assembly";
  }
  return "?";
}

namespace {

// a pose's line: the value and the bound broken (check_limits makes only these four kinds; the others
// are a move's and are written without times)
std::string describe_pose(const Violation& v) {
  char buf[160];
  switch (v.kind) {
    case Violation::Kind::too_short:
      std::snprintf(buf, sizeof buf, "link %d too short by %.4f m (%.4f < %.4f)", v.link, v.amount, v.value, v.limit);
      break;
    case Violation::Kind::too_long:
      std::snprintf(buf, sizeof buf, "link %d too long by %.4f m (%.4f > %.4f)", v.link, v.amount, v.value, v.limit);
      break;
    case Violation::Kind::hinge:
      std::snprintf(buf, sizeof buf, "hinge %s of link %d past its limit by %.4f rad (%.4f > %.4f)",
                    hinge_name(v.hinge), v.link, v.amount, v.value, v.limit);
      break;
    case Violation::Kind::assembly:
      std::snprintf(buf, sizeof buf, "on the other assembly branch: %.4f m %s the base's plane (the machine cannot pass its singularity)",
                    v.amount, v.value < 0 ? "behind" : "in front of");
      break;
    case Violation::Kind::speed:
      std::snprintf(buf, sizeof buf, "rod %d faster than its load-dependent limit by %.4f m/s", v.link, v.amount);
      break;
    case Violation::Kind::force:
      std::snprintf(buf, sizeof buf, "link %d force past its limit by %.3g N", v.link, v.amount);
      break;
    case Violation::Kind::pose:
      std::snprintf(buf, sizeof buf, "no pose (lengths not assemblable or singular)");
      break;
  }
  return buf;
}

// a move's line: the worst excess, from when and where it is worst
std::string describe_move(const Violation& v, const Violation::During& d) {
  char buf[200];
  switch (v.kind) {
    case Violation::Kind::too_short:
    case Violation::Kind::too_long:
      std::snprintf(buf, sizeof buf, "link %d %s by up to %.4f m (from t = %.3f s, worst at %.3f s)", v.link,
                    v.kind == Violation::Kind::too_short ? "too short" : "too long", v.amount, d.t_first, d.t_worst);
      break;
    case Violation::Kind::hinge:
      std::snprintf(buf, sizeof buf, "hinge %s of link %d past its limit by up to %.4f rad (from t = %.3f s, worst at %.3f s)",
                    hinge_name(v.hinge), v.link, v.amount, d.t_first, d.t_worst);
      break;
    case Violation::Kind::speed:
      std::snprintf(buf, sizeof buf, "rod %d faster than its load-dependent limit by up to %.4f m/s (from t = %.3f s, worst at %.3f s)",
                    v.link, v.amount, d.t_first, d.t_worst);
      break;
    case Violation::Kind::force:
      std::snprintf(buf, sizeof buf, "link %d force past its limit by up to %.3g N (from t = %.3f s, worst at %.3f s)", v.link,
                    v.amount, d.t_first, d.t_worst);
      break;
    case Violation::Kind::pose:
      std::snprintf(buf, sizeof buf, "no pose (lengths not assemblable or singular) from t = %.3f s", d.t_first);
      break;
    case Violation::Kind::assembly:
      std::snprintf(buf, sizeof buf, "the gripper behind the base's plane by up to %.4f m, on the other assembly branch (from t = %.3f s, worst at %.3f s)",
                    v.amount, d.t_first, d.t_worst);
      break;
  }
  return buf;
}

}  // namespace

std::string describe(const Violation& v) { return v.during ? describe_move(v, *v.during) : describe_pose(v); }

}  // namespace tripod
