#include "tripod/planner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace tripod {

namespace {

Trajectory make_trajectory(const Robot& r, Law law, const Plan& p, double T) {
  if (law == Law::link_sine) return Trajectory::link_space(r, p.l0, p.lk, T);
  return Trajectory::line(r, law, p.q0, p.qk, T);
}

// the geometric limits (service area) do not depend on T
bool geometric(const Violation& v) {
  using K = Violation::Kind;
  return v.kind == K::too_short || v.kind == K::too_long || v.kind == K::hinge || v.kind == K::pose || v.kind == K::assembly;
}

std::string short_reason(const Violation& v) {
  using K = Violation::Kind;
  char buf[120];
  switch (v.kind) {
    case K::force: std::snprintf(buf, sizeof buf, "link %d force past its limit by %.3g N", v.link, v.amount); break;
    case K::hinge: std::snprintf(buf, sizeof buf, "hinge %s past its limit by %.4f rad", hinge_name(v.hinge), v.amount); break;
    case K::too_short: std::snprintf(buf, sizeof buf, "link %d too short by %.4f m", v.link, v.amount); break;
    case K::too_long: std::snprintf(buf, sizeof buf, "link %d too long by %.4f m", v.link, v.amount); break;
    case K::speed: std::snprintf(buf, sizeof buf, "rod %d faster than its load-dependent limit by %.4f m/s", v.link, v.amount); break;
    case K::pose: std::snprintf(buf, sizeof buf, "no pose"); break;
    case K::assembly: std::snprintf(buf, sizeof buf, "the gripper behind the base's plane by %.4f m", v.amount); break;
  }
  return buf;
}

// The plan's verdict and its reasons (planner.hpp), from what was found: verdict no_duration already set
// where no duration is, else feasible exactly where the certificate is and no violation is left.
// analysis.feasible agrees with it. `how`: the line on how T was found.
void settle_verdict(Plan& p, const std::string& how) {
  using V = Plan::Verdict;
  const Certificate& c = p.certificate;
  p.reasons.clear();
  if (p.verdict == V::no_duration) {
    p.reasons.push_back(p.least_T_note);
    for (const auto& v : p.analysis.violations) p.reasons.push_back(describe(v));
  } else if (p.analysis.violations.empty() && c.feasible()) {
    p.verdict = V::feasible;
    p.reasons.push_back(describe(c));
    p.reasons.push_back(how);
  } else {
    p.verdict = V::infeasible;
    for (const auto& v : p.analysis.violations) p.reasons.push_back(describe(v));
    // (undecided: no witness among the violations; the certificate's line says where it stayed open)
    if (!c.feasible() && c.verdict != Certificate::Verdict::infeasible) p.reasons.push_back(describe(c));
    // a T given: what the search found, if it ran (the least feasible, or why there is none)
    if (!p.T_auto && p.law != Law::fastest && p.least_T) {
      char b[96];
      std::snprintf(b, sizeof b, "T given; the least feasible is %.6g s", *p.least_T);
      p.reasons.push_back(b);
    } else if (!p.T_auto && p.law != Law::fastest && p.least_T_note.rfind("no duration", 0) == 0) {
      p.reasons.push_back("T given; " + p.least_T_note);
    }
  }
  p.analysis.feasible = p.verdict == V::feasible;
}

// how T was found, for the reasons of a feasible plan
std::string how_T(const Plan& p) {
  if (p.law == Law::fastest) return "T " + p.least_T_note;
  if (p.T_auto) return "T the least certified duration (" + p.least_T_note + ")";
  char b[96] = "";
  if (p.least_T) std::snprintf(b, sizeof b, "; the least feasible is %.6g s", *p.least_T);
  return std::string("T given") + b;
}

}  // namespace

const char* verdict_name(Plan::Verdict v) {
  switch (v) {
    case Plan::Verdict::feasible: return "feasible";
    case Plan::Verdict::infeasible: return "infeasible";
    case Plan::Verdict::no_duration: return "no_duration";
  }
  return "?";
}

LeastDuration least_feasible_T(const Robot& r, const Plan& p, double payload, bool from_estimate) {
  LeastDuration least;
  if (p.law == Law::fastest) {
    least.T = p.T, least.note = "the fastest law is its own least duration";
    return least;
  }
  // the path's geometry is kept from one trial to the next
  CertifiedPath path(r, make_trajectory(r, p.law, p, kMaxDuration), payload);
  // geometry first: a path outside the service area stays outside at every T. (A path the check
  // refuses is refused at the first T; every later T lies in (0, kMaxDuration] and is taken.)
  const auto slow_or = path.at(kMaxDuration);
  if (!slow_or) {
    least.note = "no duration certified: " + slow_or.error().message;
    return least;
  }
  auto certified = [&](double T) {
    auto c = path.at(T);
    return c ? *c : Certificate{};
  };
  const Certificate slow = *slow_or;
  if (!slow.feasible()) {
    const Violation v = Violation::of_move(slow.kind, slow.link, slow.hinge, slow.t, slow.t, slow.amount);
    if (slow.verdict == Certificate::Verdict::undecided)
      least.note = "no duration certified: even a very slow move is " + describe(slow);
    else if (geometric(v))
      least.note = "no duration: the path leaves the service area (" + short_reason(v) + ")";
    else
      least.note = "no duration: even a very slow move breaks a limit (" + short_reason(v) + ")";
    return least;
  }
  // From the instants' own least T (CertifiedPath::estimate): certified a hair above it, and the instant
  // that needs it broken for certain 1e-6 below that (so the least feasible T itself lies within 1e-6).
  const CertifiedPath::Estimate e = from_estimate ? path.estimate() : CertifiedPath::Estimate{};
  if (e.T >= kMinDuration && e.T * (1 + 6e-7) <= kMaxDuration) {
    for (double above : {2e-7, 6e-7}) {  // (below 1e-6: the instant needs e.T itself)
      const double hi = e.T * (1 + above);
      const Certificate c = certified(hi);
      if (!c.feasible()) continue;
      if (path.broken(hi / (1 + 1e-6), e.tau)) {
        least.T = hi, least.note = "certified (every instant) at T; 1e-6 below it an instant breaks a limit";
        least.certificate = c;
        return least;
      }
      break;
    }
  }
  // Otherwise a bracket, by doubling from 1 s: lo not certified, hi certified; then bisection on certified trials.
  // The path's geometry is kept from one trial to the next, so a trial after the first costs little
  // more than the limits' test on the sub-intervals already there.
  double hi = 1.0;
  while (!certified(hi).feasible() && hi < kMaxDuration) hi = std::min(kMaxDuration, hi * 2);
  double lo = hi / 2;
  while (lo > 1e-3 && certified(lo).feasible()) hi = lo, lo /= 2;
  for (int k = 0; k < 60 && hi - lo > 1e-6 * hi; ++k) {
    const double m = 0.5 * (lo + hi);
    (certified(m).feasible() ? hi : lo) = m;
  }
  least.T = hi, least.note = "certified (every instant) at T; bisection to 1e-6 relative";
  least.certificate = certified(hi);
  return least;
}

std::optional<Vec3> farthest_holdable(const Robot& r, const Lengths& l0, const Vec3& from, const Vec3& to, double payload,
                                      double fraction) {
  PositioningOptions popt;
  popt.hold_payload = payload;
  popt.hold_fraction = fraction;
  auto ok = [&](double s) {
    auto p = position(r, l0, from + s * (to - from), popt);
    return p.ok() && p->reachable;
  };
  const int n = 200;
  int last = -1;
  for (int k = n; k >= 0 && last < 0; --k)
    if (ok(static_cast<double>(k) / n)) last = k;
  if (last < 0) return std::nullopt;
  double a = static_cast<double>(last) / n;
  if (last < n) {
    double b = static_cast<double>(last + 1) / n;
    for (int k = 0; k < 50; ++k) {
      const double m = 0.5 * (a + b);
      (ok(m) ? a : b) = m;
    }
  }
  return from + a * (to - from);
}

Outcome<double> eq17_end_tilt(const Robot& r, double phi0, double mu) {
  if (!std::isfinite(mu) || mu <= -12) return Error{Error::Code::invalid_argument, "mu must be finite and > -12"};
  const double phi_T = 12 * phi0 / (12 + mu);
  // the tilts link 4 (and its hinges) allow, widened to the start's own when it lies outside them
  const double lo = std::min(r.phi_range.min, phi0), hi = std::max(r.phi_range.max, phi0);
  if (std::isfinite(phi_T) && phi_T >= lo && phi_T <= hi) return phi_T;
  // the factors that keep the end within [lo, hi] from this phi0 (phi(T) has phi0's sign; 12 + mu > 0)
  const double far = phi0 > 0 ? hi : lo, near = phi0 > 0 ? lo : hi;
  const double mu_min = 12 * phi0 / far - 12;
  const double mu_max = near * phi0 > 0 ? 12 * phi0 / near - 12 : HUGE_VAL;
  char range[96], m[320];
  if (std::isfinite(mu_max)) std::snprintf(range, sizeof range, "lie in [%.6g, %.6g]", mu_min, mu_max);
  else std::snprintf(range, sizeof range, "be at least %.6g", mu_min);
  std::snprintf(m, sizeof m,
                "mu = %.17g: eq. 17 ends the tilt at 12 phi0 / (12 + mu) = %.4g rad, outside the tilts link 4 allows, "
                "[%.4f, %.4f] rad; from this start (phi0 = %.4f rad) mu must %s",
                mu, phi_T, lo, hi, phi0, range);
  return Error{Error::Code::invalid_argument, m};
}

namespace {

Outcome<Plan> plan_once(const Robot& r, const Lengths& l0, const Vec3& target, const PlanOptions& opt) {
  if (opt.T && !(*opt.T >= kMinDuration && *opt.T <= kMaxDuration))
    return Error{Error::Code::invalid_argument, "T must be within [1e-3, 1e4] s"};
  if (!(opt.dt >= 1e-4 && opt.dt <= 10)) return Error{Error::Code::invalid_argument, "dt must be within [1e-4, 10] s"};
  if (opt.T && *opt.T / opt.dt > 1e6)
    return Error{Error::Code::invalid_argument, "T / dt must be at most 1e6 samples"};
  if (auto m = check_payload(opt.payload); !m) return m.error();
  auto q0 = forward_kinematics(r, l0);
  if (!q0) return Error{Error::Code::invalid_argument, "start lengths: " + q0.error().message};
  const bool line = opt.law == Law::line_cubic || opt.law == Law::line_soft;
  std::optional<double> eq17_phi;  // (mu enters here: its end tilt must be one the base can take)
  if (line && opt.phi_law == PhiLaw::eq17) {
    auto e = eq17_end_tilt(r, q0->phi, opt.mu);
    if (!e) return e.error();
    eq17_phi = *e;
  }
  PositioningOptions popt;
  if (opt.hold_forces) popt.hold_payload = opt.payload, popt.hold_fraction = opt.hold_fraction;
  Outcome<Positioning> pos = Positioning{};
  if (opt.end_lengths) {
    // the end configuration given: its pose, and whether it is within every limit
    auto qe = forward_kinematics(r, *opt.end_lengths);
    if (!qe) return Error{Error::Code::invalid_argument, "end lengths: " + qe.error().message};
    Positioning e;
    e.pose = *qe;
    e.l = *opt.end_lengths;
    e.target = e.nearest = qe->p_OM;
    e.reasons = check_limits(r, *qe, e.l);
    e.reachable = e.reasons.empty();
    e.reason_phi = qe->phi;
    pos = e;
  } else {
    pos = position(r, l0, target, popt);
  }
  if (!pos) return pos.error();
  Plan p;
  Certificate at_least;  // the certificate at the least T, when it is searched
  p.law = opt.law;
  p.positioning = *pos;
  p.target_reachable = pos->reachable;
  p.l0 = l0;
  p.q0 = *q0;
  p.qk = pos->pose;
  p.lk = pos->l;
  // the tilt law of the line laws
  if (opt.law == Law::line_cubic || opt.law == Law::line_soft) {
    if (eq17_phi) {
      p.mu = opt.mu;
      p.qk.phi = *eq17_phi;
      p.lk = inverse_kinematics(r, p.qk);
    } else {
      p.mu_defined = std::abs(p.qk.phi) > 1e-12;
      p.mu = p.mu_defined ? 12 * (q0->phi / p.qk.phi - 1) : 0;
    }
  }
  if (opt.law == Law::fastest) {
    auto tp = fastest_timing(r, p.l0, p.lk, opt.payload);
    if (!tp && tp.error().code != Error::Code::not_reachable) return tp.error();
    if (tp) {
      p.topp = *tp;
      p.T = tp->T;
      p.trajectory = Trajectory::link_space_timed(r, p.l0, p.lk, tp->timing);
      p.least_T = p.T;
      p.least_T_note = "time-optimal along the link-space line";
    } else {
      // no timing along the link-space line: an answer. The same line, slowly (link-sine), shows why
      p.verdict = Plan::Verdict::no_duration;
      const std::string m = tp.error().message, head = "fastest: ";
      p.least_T_note = "no duration: " + (m.rfind(head, 0) == 0 ? m.substr(head.size()) : m);
      p.T = 1e2;
      p.trajectory = make_trajectory(r, Law::link_sine, p, p.T);
    }
  } else {
    if (opt.find_least_T || !opt.T) {
      LeastDuration least = least_feasible_T(r, p, opt.payload);
      p.least_T = least.T, p.least_T_note = std::move(least.note), at_least = least.certificate;
    } else {
      p.least_T_note = "not searched";
    }
    p.T_auto = !opt.T;
    if (opt.T) p.T = *opt.T;
    else if (p.least_T) p.T = *p.least_T;
    else p.T = 1e2, p.verdict = Plan::Verdict::no_duration;  // nothing feasible: analyse a slow move to show why
    p.trajectory = make_trajectory(r, opt.law, p, p.T);
  }
  if (opt.figures) p.analysis = analyse(r, p.trajectory, opt.payload, opt.dt);
  const CertifyOptions copt;
  // at the least T the search has just certified it
  const bool searched = p.T_auto && p.least_T && p.T == *p.least_T && p.law != Law::fastest;
  if (searched) {
    p.certificate = at_least;
  } else {
    auto cert = certify(r, p.trajectory, opt.payload, copt);
    if (!cert) return cert.error();
    p.certificate = std::move(*cert);
  }
  // the verdict is the certificate's: a violation between the samples is shown by its witness, and one
  // on a sample within the certificate's tolerance (a move that touches a limit) is none
  const Certificate& c = p.certificate;
  if (c.verdict == Certificate::Verdict::infeasible && p.analysis.violations.empty())
    p.analysis.violations.push_back(Violation::of_move(c.kind, c.link, c.hinge, c.t, c.t, c.amount));
  if (c.feasible())
    std::erase_if(p.analysis.violations, [&](const Violation& v) {
      const double tol = copt.tolerance * (v.kind == Violation::Kind::force ? r.spec.force_max : 1.0);
      return v.kind != Violation::Kind::pose && v.amount <= tol;
    });
  if (opt.law == Law::line_cubic || opt.law == Law::line_soft) p.angles = line_angles(r, p.q0, p.qk);
  // no duration: the headline names the worst violation of the move the figures are of, with the same
  // amount its line among the violations gives
  if (p.verdict == Plan::Verdict::no_duration && opt.law != Law::fastest && !p.analysis.violations.empty()) {
    const auto worst = std::max_element(p.analysis.violations.begin(), p.analysis.violations.end(),
                                        [](const Violation& a, const Violation& b) { return a.amount < b.amount; });
    const bool geo = geometric(*worst);
    char t[48];
    std::snprintf(t, sizeof t, "%.0f s", p.T);
    p.least_T_note = std::string(geo ? "no duration: the path leaves the service area (" : "no duration: even a very slow move breaks a limit (") +
                     short_reason(*worst) + (geo ? ")" : std::string(" in the ") + t + " move analysed)");
  }
  settle_verdict(p, how_T(p));
  return p;
}

}  // namespace

Outcome<Plan> plan_blend(const Robot& r, const MotionState& from, const Plan& end, const PlanOptions& opt) {
  if (opt.T && !(*opt.T >= kMinDuration && *opt.T <= kMaxDuration))
    return Error{Error::Code::invalid_argument, "T must be within [1e-3, 1e4] s"};
  if (auto m = check_payload(opt.payload); !m) return m.error();
  for (int i = 0; i < 4; ++i)
    if (!std::isfinite(from.l[i]) || !std::isfinite(from.ld[i]) || !std::isfinite(from.ldd[i]) || !std::isfinite(end.lk[i]))
      return Error{Error::Code::invalid_argument, "blend: a state or an end that is not finite"};
  auto q0 = forward_kinematics(r, from.l);
  if (!q0) return Error{Error::Code::invalid_argument, "blend's start: " + q0.error().message};
  const Vec4 ld(from.ld[0], from.ld[1], from.ld[2], from.ld[3]), ldd(from.ldd[0], from.ldd[1], from.ldd[2], from.ldd[3]);
  Plan p;
  p.law = Law::blend;
  p.positioning = end.positioning;
  p.target_reachable = end.target_reachable;
  p.l0 = from.l;
  p.q0 = *q0;
  p.qk = end.qk;
  p.lk = end.lk;
  auto blend = [&](double T) { return Trajectory::blend(r, p.l0, ld, ldd, p.lk, T); };
  // each duration's certificate; the first refusal is kept, and answered after the search
  std::optional<Error> refused;
  auto certified = [&](double T) {
    auto c = certify(r, blend(T), opt.payload);
    if (c) return std::move(*c);
    if (!refused) refused = c.error();
    return Certificate{};
  };
  Certificate cert;
  if (opt.T) {
    p.T = *opt.T;
    p.least_T_note = "not searched";
    cert = certified(p.T);
  } else {
    p.T_auto = true;
    double travel = 0;
    for (int i = 0; i < 4; ++i) travel = std::max(travel, std::abs(p.lk[i] - p.l0[i]));
    // from the first guess up by factors of 1.1 until one is certified, or down while they are; then
    // bisected between the last not certified and the first certified
    double T = std::max(0.05, 1.875 * travel / r.spec.speed_unloaded), lo = 0, hi = 0;
    Certificate at_hi;
    cert = certified(T);
    if (cert.feasible()) {
      hi = T, at_hi = cert;
      for (int k = 0; k < 40 && lo == 0; ++k) {
        const double down = hi / 1.1;
        if (down < 0.05) break;
        const Certificate c = certified(down);
        if (c.feasible()) hi = down, at_hi = c;
        else lo = down;
      }
    } else {
      lo = T;
      while (hi == 0 && lo * 1.1 <= kMaxBlend) {
        const double up = lo * 1.1;
        const Certificate c = certified(up);
        if (c.feasible()) hi = up, at_hi = c;
        else lo = up;
      }
    }
    const bool found = hi > 0;
    if (found && lo > 0)
      while (hi - lo > 2e-3 * hi) {
        const double m = 0.5 * (lo + hi);
        const Certificate c = certified(m);
        if (c.feasible()) hi = m, at_hi = c;
        else lo = m;
      }
    if (found) T = hi, cert = at_hi;
    if (found) {
      p.T = T;
      p.least_T = T;
      p.least_T_note = "the least certified duration of a scan by factors of 1.1, bisected to 0.2 %";
    } else {
      p.T = kMaxBlend;
      p.verdict = Plan::Verdict::no_duration;
      p.least_T_note = "no duration up to " + std::to_string(int(kMaxBlend)) + " s is certified from this state";
      cert = certified(p.T);
    }
  }
  if (refused) return *refused;
  p.trajectory = blend(p.T);
  p.certificate = cert;
  if (opt.figures) p.analysis = analyse(r, p.trajectory, opt.payload, opt.dt);
  const Certificate& c = p.certificate;
  if (c.verdict == Certificate::Verdict::infeasible && p.analysis.violations.empty())
    p.analysis.violations.push_back(Violation::of_move(c.kind, c.link, c.hinge, c.t, c.t, c.amount));
  if (c.feasible()) {
    const CertifyOptions copt;
    std::erase_if(p.analysis.violations, [&](const Violation& v) {
      const double tol = copt.tolerance * (v.kind == Violation::Kind::force ? r.spec.force_max : 1.0);
      return v.kind != Violation::Kind::pose && v.amount <= tol;
    });
  }
  settle_verdict(p, how_T(p));
  return p;
}

Outcome<Plan> plan(const Robot& r, const Lengths& l0, const Vec3& target, const PlanOptions& opt) {
  auto p = plan_once(r, l0, target, opt);
  if (!p || !opt.hold_forces || p->verdict != Plan::Verdict::no_duration || opt.law == Law::fastest) return p;
  // The end tilt held the payload at rest right at its limit, and the law's own acceleration at the end
  // (line-cubic's is not zero) takes a link past it at every duration. A tilt with room to spare: the
  // static forces within a little less of the limit, until one has a duration.
  for (double spare : {1e-3, 1e-2, 5e-2}) {
    PlanOptions o = opt;
    o.hold_fraction = opt.hold_fraction * (1 - spare);
    auto q = plan_once(r, l0, target, o);
    if (!q) return q;
    if (q->verdict != Plan::Verdict::no_duration && q->target_reachable) {
      char n[160];
      std::snprintf(n, sizeof n, "the end tilt holds the payload within %.4g of the force limit (%.4g asked: its edge left no duration)",
                    o.hold_fraction, opt.hold_fraction);
      Plan out = q.value();
      out.least_T_note += std::string("; ") + n;
      out.reasons.push_back(n);
      return out;
    }
  }
  return p;
}

}  // namespace tripod
