// tripod._tripod: the Python binding of the core, io and sim libraries (pybind11). The Python package
// around it (python/tripod/__init__.py) adds the tables and the station's client.
//
// Conventions (python/README.md):
// - a pose is (x, y, z, phi), lengths are (l1, l2, l3, l4); the vectorised calls take one row (shape
//   (4,)) or many (shape (N, 4)) and answer in the same shape;
// - a single call that fails raises tripod.Error with the one-line message the tool prints; in a batch
//   the row is NaN (and a mask says which rows hold a value);
// - long calls run without the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>

#include "host/dcu_config.hpp"
#include "host/program.hpp"
#include "host/telemetry.hpp"
#include "sim/closed_loop.hpp"
#include "tripod/certify.hpp"
#include "tripod/dynamics.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"
#include "tripod/kinematics.hpp"
#include "tripod/limits.hpp"
#include "tripod/planner.hpp"
#include "tripod/positioning.hpp"
#include "tripod/workspace.hpp"

namespace py = pybind11;
using namespace tripod;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// ---- errors -----------------------------------------------------------------------------------------

// what becomes tripod.Error: the message, and a code word (the core's Error::Code by name)
struct TripodError : std::runtime_error {
  std::string code;
  TripodError(const std::string& m, std::string c) : std::runtime_error(m), code(std::move(c)) {}
};

[[noreturn]] void fail(const std::string& message, const char* code = "invalid_argument") { throw TripodError(message, code); }
[[noreturn]] void fail(const std::string& prefix, const Error& e) { throw TripodError(prefix + e.message, code_name(e.code)); }

std::string fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string fmt(const char* f, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof buf, f, ap);
  va_end(ap);
  return buf;
}

PyObject* g_error = nullptr;  // tripod.Error (a ValueError), made at import and never freed

// ---- the robot --------------------------------------------------------------------------------------

// a Robot shared by what refers to it (a Trajectory keeps a pointer to its robot)
struct PyRobot {
  std::shared_ptr<const Robot> r;
  const Robot& operator*() const { return *r; }
};

PyRobot hold(Robot r) { return PyRobot{std::make_shared<const Robot>(std::move(r))}; }

const char* branch_name(Branch b) { return b == Branch::working ? "working" : "mirror"; }
Branch parse_branch(const std::string& s, const char* what) {
  if (s == "working") return Branch::working;
  if (s == "mirror") return Branch::mirror;
  fail(std::string(what) + ": expected working or mirror, got '" + s + "'");
}

py::list vec(const Vec3& v) { return py::cast(std::vector<double>{v.x(), v.y(), v.z()}); }
py::list vec4(const Vec4& v) { return py::cast(std::vector<double>{v[0], v[1], v[2], v[3]}); }
py::list lens(const Lengths& l) { return py::cast(std::vector<double>(l.begin(), l.end())); }

py::dict spec_dict(const RobotSpec& s) {
  py::list length;
  for (const auto& rg : s.length) length.append(py::make_tuple(rg.min, rg.max));
  py::dict hinges;
  for (int i = 0; i < kHingeCount; ++i) {
    const auto& h = s.hinge[i];
    py::dict d;
    d["enabled"] = h.enabled;
    d["axis"] = vec(h.axis);
    d["half_angle"] = h.half_angle;
    hinges[hinge_name(static_cast<HingeId>(i))] = d;
  }
  py::dict d;
  d["name"] = s.name;
  d["OB"] = s.OB, d["OA"] = s.OA, d["OK"] = s.OK, d["DK"] = s.DK;
  d["length"] = length;
  d["force_max"] = s.force_max, d["speed_unloaded"] = s.speed_unloaded, d["speed_full_load"] = s.speed_full_load;
  d["m"] = s.m, d["m_A"] = s.m_A, d["m_G"] = s.m_G, d["gravity"] = s.gravity;
  d["hinge_limits"] = s.hinge_limits;
  d["assembly"] = branch_name(s.assembly);
  d["hinges"] = hinges;
  d["singularity_threshold"] = s.singularity_threshold;
  return d;
}

double num(const py::handle& v, const std::string& key) {
  try {
    return v.cast<double>();
  } catch (const py::cast_error&) {
    fail(key + ": expected a number");
  }
}

// the spec `base` with the keyword arguments' values; an unknown keyword is a TypeError, as Python's own
RobotSpec apply(RobotSpec s, const py::dict& kw) {
  for (const auto& [k, v] : kw) {
    const std::string key = py::str(k);
    if (key == "name") s.name = py::str(v);
    else if (key == "OB") s.OB = num(v, key);
    else if (key == "OA") s.OA = num(v, key);
    else if (key == "OK") s.OK = num(v, key);
    else if (key == "DK") s.DK = num(v, key);
    else if (key == "force_max") s.force_max = num(v, key);
    else if (key == "speed_unloaded") s.speed_unloaded = num(v, key);
    else if (key == "speed_full_load") s.speed_full_load = num(v, key);
    else if (key == "m") s.m = num(v, key);
    else if (key == "m_A") s.m_A = num(v, key);
    else if (key == "m_G") s.m_G = num(v, key);
    else if (key == "gravity") s.gravity = num(v, key);
    else if (key == "singularity_threshold") s.singularity_threshold = num(v, key);
    else if (key == "hinge_limits") s.hinge_limits = v.cast<bool>();
    else if (key == "assembly") s.assembly = parse_branch(py::str(v), "assembly");
    else if (key == "length") {
      const auto rows = v.cast<std::vector<std::vector<double>>>();
      if (rows.size() != 4) fail("length: expected four (min, max) ranges");
      for (int i = 0; i < 4; ++i) {
        if (rows[i].size() != 2) fail("length: expected four (min, max) ranges");
        s.length[i] = Range{rows[i][0], rows[i][1]};
      }
    } else if (key == "hinges") {
      for (const auto& [hk, hv] : v.cast<py::dict>()) {
        const std::string hn = py::str(hk);
        int idx = -1;
        for (int i = 0; i < kHingeCount; ++i)
          if (hn == hinge_name(static_cast<HingeId>(i))) idx = i;
        if (idx < 0) fail("hinges: unknown hinge '" + hn + "' (A, B, C, D, A4)");
        HingeLimit& h = s.hinge[idx];
        for (const auto& [fk, fv] : hv.cast<py::dict>()) {
          const std::string f = py::str(fk);
          if (f == "enabled") h.enabled = fv.cast<bool>();
          else if (f == "half_angle") h.half_angle = num(fv, "hinges." + hn + ".half_angle");
          else if (f == "axis") {
            const auto a = fv.cast<std::vector<double>>();
            if (a.size() != 3) fail("hinges." + hn + ".axis: expected three numbers");
            h.axis = Vec3(a[0], a[1], a[2]);
          } else {
            fail("hinges." + hn + ": unknown field '" + f + "' (enabled, axis, half_angle)");
          }
        }
      }
    } else {
      throw py::type_error("Robot: unexpected keyword argument '" + key + "'");
    }
  }
  return s;
}

PyRobot make(const RobotSpec& s) {
  auto r = make_robot(s);
  if (!r) fail("", r.error());
  return hold(*r);
}

// the tool's load(): the file, and the DCU settings it configures (host::dcu_contents)
PyRobot checked(Outcome<Robot> r, const std::string& name, std::optional<bool> hinge_limits) {
  if (!r) fail("", r.error());
  if (auto d = host::dcu_contents(*r); !d) fail(name + ": " + d.error().message, code_name(d.error().code));
  if (hinge_limits && *hinge_limits != r->spec.hinge_limits) {
    RobotSpec s = r->spec;
    s.hinge_limits = *hinge_limits;
    auto r2 = make_robot(s);
    if (!r2) fail(name + ": ", r2.error());
    return hold(*r2);
  }
  return hold(*r);
}

// the same robot on the other branch (workspace --branch mirror)
std::shared_ptr<const Robot> on_branch(const PyRobot& self, const std::string& branch) {
  const Branch b = parse_branch(branch, "branch");
  if (b == self.r->spec.assembly) return self.r;
  Robot rw = *self.r;
  rw.spec.assembly = b;
  return std::make_shared<const Robot>(std::move(rw));
}

// ---- arrays -----------------------------------------------------------------------------------------

using Arr = py::array_t<double, py::array::c_style | py::array::forcecast>;

// rows of `width` numbers: one (shape (width,)) or many (shape (N, width))
struct Rows {
  Arr a;
  const double* p = nullptr;
  ssize_t n = 0;
  bool single = false;
  const double* row(ssize_t i) const { return p + i * width; }
  int width = 0;
};

Rows rows_of(const py::handle& obj, int width, const std::string& what) {
  Rows r;
  try {
    r.a = Arr::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!r.a) fail(what + ": expected numbers");
  r.width = width;
  if (r.a.ndim() == 1 && r.a.shape(0) == width) {
    r.n = 1, r.single = true;
  } else if (r.a.ndim() == 2 && r.a.shape(1) == width) {
    r.n = r.a.shape(0);
  } else {
    std::string shape = "(";
    for (ssize_t k = 0; k < r.a.ndim(); ++k) shape += (k ? ", " : "") + std::to_string(r.a.shape(k));
    shape += r.a.ndim() == 1 ? ",)" : ")";
    fail(fmt("%s: expected shape (%d,) or (N, %d), got %s", what.c_str(), width, width, shape.c_str()));
  }
  r.p = r.a.data();
  return r;
}

bool finite_row(const double* v, int n) {
  for (int k = 0; k < n; ++k)
    if (!std::isfinite(v[k])) return false;
  return true;
}

Arr out_like(const Rows& in, int width) {
  if (in.single) return Arr(std::vector<ssize_t>{width});
  return Arr(std::vector<ssize_t>{in.n, width});
}

py::object mask_like(const Rows& in, const std::vector<char>& ok) {
  if (in.single) return py::bool_(ok[0] != 0);
  py::array_t<bool> m(in.n);
  auto* p = m.mutable_data();
  for (ssize_t i = 0; i < in.n; ++i) p[i] = ok[i] != 0;
  return m;
}

Pose pose_of(const double* v) { return Pose{Vec3(v[0], v[1], v[2]), v[3]}; }
Lengths lengths_of(const double* v) { return Lengths{v[0], v[1], v[2], v[3]}; }

Pose one_pose(const py::handle& q, const std::string& what) {
  const Rows r = rows_of(q, 4, what);
  if (!r.single) fail(what + ": expected one pose (x, y, z, phi)");
  if (!finite_row(r.p, 4)) fail(what + ": expected finite numbers");
  return pose_of(r.p);
}
Lengths one_lengths(const py::handle& l, const std::string& what) {
  const Rows r = rows_of(l, 4, what);
  if (!r.single) fail(what + ": expected one set of lengths (l1, l2, l3, l4)");
  if (!finite_row(r.p, 4)) fail(what + ": expected finite numbers");
  return lengths_of(r.p);
}
Vec3 one_point(const py::handle& p, const std::string& what) {
  const Rows r = rows_of(p, 3, what);
  if (!r.single) fail(what + ": expected one point (x, y, z)");
  if (!finite_row(r.p, 3)) fail(what + ": expected finite numbers");
  return Vec3(r.p[0], r.p[1], r.p[2]);
}

Arr table_array(const io::Table& t) {
  const ssize_t rows = static_cast<ssize_t>(t.rows()), cols = static_cast<ssize_t>(t.cols.size());
  Arr a(std::vector<ssize_t>{rows, cols});
  double* p = a.mutable_data();
  for (ssize_t j = 0; j < cols; ++j)
    for (ssize_t i = 0; i < rows; ++i) p[i * cols + j] = t.cols[j][i];
  return a;
}

// ---- JSON-like answers, as the tool prints them -------------------------------------------------------

// a pose's (value, limit) or a move's (t_first, t_worst), in the tool's keys
py::list violations(const std::vector<Violation>& vs) {
  py::list a;
  for (const auto& v : vs) {
    py::dict d;
    d["kind"] = kind_name(v.kind);
    d["link"] = v.link;
    if (v.during) d["t_first"] = v.during->t_first, d["t_worst"] = v.during->t_worst;
    else d["value"] = v.value, d["limit"] = v.limit;
    d["amount"] = v.amount;
    d["message"] = describe(v);
    if (v.kind == Violation::Kind::hinge) d["hinge"] = hinge_name(v.hinge);
    a.append(d);
  }
  return a;
}

py::dict singularity_dict(const Singularity& s) {
  py::dict d;
  d["measure"] = s.measure, d["gripper"] = s.gripper, d["base"] = s.base, d["singular"] = s.singular;
  return d;
}

py::dict certificate_dict(const Certificate& c) {
  py::dict d;
  d["verdict"] = verdict_name(c.verdict);
  d["sub_intervals"] = c.intervals;
  d["first_look"] = c.natural;
  d["message"] = describe(c);
  if (c.verdict != Certificate::Verdict::feasible) {
    d["kind"] = kind_name(c.kind);
    d["link"] = c.link;
    d["t"] = c.t;
    if (c.verdict == Certificate::Verdict::infeasible) d["amount"] = c.amount;
    else d["t_end"] = c.t_end;
    if (c.kind == Violation::Kind::hinge) d["hinge"] = hinge_name(c.hinge);
  }
  return d;
}

py::object opt(const std::optional<double>& v) { return v ? py::object(py::float_(*v)) : py::object(py::none()); }

py::dict analysis_dict(const Analysis& a) {
  py::dict d;
  d["feasible"] = a.feasible;
  d["violations"] = violations(a.violations);
  d["rod_travel"] = lens(a.rod_travel);
  d["total_travel"] = a.total_travel;
  d["sign_changes"] = py::cast(std::vector<int>(a.sign_changes.begin(), a.sign_changes.end()));
  py::list times;
  for (const auto& t : a.change_times) times.append(py::cast(t));
  d["sign_change_times"] = times;
  d["peak_speed"] = lens(a.peak_speed);
  d["peak_force"] = lens(a.peak_force);
  d["min_speed_margin"] = a.min_speed_margin;
  d["path_length"] = a.path_length;
  d["max_eq10_mismatch"] = a.max_eq10_mismatch;
  d["samples"] = a.samples;
  py::dict fin;
  fin["l"] = lens(a.final.l);
  fin["p_OM"] = vec(a.final.q.p_OM);
  fin["phi"] = a.final.q.phi;
  fin["F"] = lens(a.final_force);
  d["final"] = fin;
  return d;
}

// the tool's `plan --json` object (apps/tripod/app.cpp's plan_json, written again here from the Plan)
py::dict plan_dict(const Plan& p) {
  const Analysis& a = p.analysis;
  std::string reason;
  for (const auto& v : p.positioning.reasons) reason += (reason.empty() ? "" : "; ") + describe(v);
  const bool found = p.verdict != Plan::Verdict::no_duration;
  py::dict j;
  j["law"] = law_name(p.law);
  j["verdict"] = verdict_name(p.verdict);
  j["reasons"] = py::cast(p.reasons);
  j["feasible"] = a.feasible;
  j["certificate"] = certificate_dict(p.certificate);
  j["violations"] = violations(a.violations);
  j["T"] = found ? py::object(py::float_(p.T)) : py::object(py::none());
  j["T_auto"] = p.T_auto;
  j["least_T"] = opt(p.least_T);
  j["least_T_note"] = p.least_T_note;
  j["rod_travel"] = lens(a.rod_travel);
  j["total_travel"] = a.total_travel;
  j["sign_changes"] = py::cast(std::vector<int>(a.sign_changes.begin(), a.sign_changes.end()));
  py::list times;
  for (const auto& t : a.change_times) times.append(py::cast(t));
  j["sign_change_times"] = times;
  j["peak_speed"] = lens(a.peak_speed);
  j["peak_force"] = lens(a.peak_force);
  j["path_length"] = a.path_length;
  j["samples"] = a.samples;
  j["target_reachable"] = p.target_reachable;
  j["target_reason"] = p.positioning.force_limited && reason.empty() ? "every reachable tilt there overloads a link at rest (--hold-forces)" : reason;
  j["force_limited"] = p.positioning.force_limited;
  py::dict end;
  end["p_OM"] = vec(p.qk.p_OM), end["phi"] = p.qk.phi, end["l"] = lens(p.lk);
  j["end"] = end;
  py::dict fin;
  fin["l"] = lens(a.final.l), fin["p_OM"] = vec(a.final.q.p_OM), fin["phi"] = a.final.q.phi, fin["F"] = lens(a.final_force);
  j["final"] = fin;
  if (p.law == Law::line_cubic || p.law == Law::line_soft) {
    j["mu"] = p.mu_defined ? py::object(py::float_(p.mu)) : py::object(py::none());
    if (p.angles) {
      py::dict an;
      an["beta"] = p.angles->beta, an["gamma"] = p.angles->gamma, an["alpha"] = p.angles->alpha, an["delta"] = p.angles->delta;
      an["predicted_sign_changes_links_2_3"] = py::make_tuple(p.angles->predicted_changes[1], p.angles->predicted_changes[2]);
      an["predicted_path_length_links_2_3"] = py::make_tuple(p.angles->predicted_path_length[0], p.angles->predicted_path_length[1]);
      an["eq10_max_mismatch"] = a.max_eq10_mismatch;
      j["angles"] = an;
    }
  }
  if (!found) {
    j["reason"] = p.least_T_note;
    j["analysed_T"] = p.T;
    j["analysed_law"] = law_name(p.law == Law::fastest ? Law::link_sine : p.law);
  }
  if (p.topp) {
    py::dict f;
    f["T"] = p.topp->T, f["lower_bound_path"] = p.topp->T_lower_path, f["lower_bound_any"] = p.topp->T_lower_any;
    f["gap_to_lower_bound_any"] = p.topp->T / p.topp->T_lower_any - 1;
    f["grid"] = p.topp->grid;
    j["fastest"] = f;
  }
  return j;
}

py::dict motion_dict(const MotionState& m) {
  py::dict d;
  d["t"] = m.t;
  d["l"] = lens(m.l), d["ld"] = lens(m.ld), d["ldd"] = lens(m.ldd);
  d["q"] = py::cast(std::vector<double>{m.q.p_OM.x(), m.q.p_OM.y(), m.q.p_OM.z(), m.q.phi});
  d["qd"] = vec4(m.qd), d["qdd"] = vec4(m.qdd);
  d["ok"] = m.ok;
  return d;
}

// ---- argument checks (the tool's, naming the keyword instead of the option) --------------------------

double payload_of(double m) {
  if (auto ok = check_payload(m); !ok) fail(ok.error().message);
  return m;
}

PhiChoice phi_of(const py::object& phi) {
  if (phi.is_none()) return std::nullopt;
  const double v = num(phi, "phi");
  if (!std::isfinite(v) || std::abs(v) > 1e2) fail("phi: expected a finite angle of magnitude at most 100 rad");
  return v;
}

Law law_of(const std::string& s) {
  const Outcome<Law> law = parse_law(s);  // (never the blend: not a law a user asks for)
  if (!law) fail("law: expected link-sine, line-cubic, line-soft or fastest, got '" + s + "'");
  return *law;
}

std::optional<double> duration_of(const py::object& T, Law law) {
  if (T.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(T)) {
    if (T.cast<std::string>() == "auto") return std::nullopt;
    fail("T: expected a duration [s] or 'auto', got '" + T.cast<std::string>() + "'");
  }
  if (law == Law::fastest) fail("T: the fastest law finds its own duration (the time-optimal one): leave T out");
  const double v = num(T, "T");
  if (!(v >= kMinDuration && v <= kMaxDuration)) fail("T: expected a duration in [1e-3, 1e4] s or auto");
  return v;
}

double hold_fraction_of(const py::object& f, bool hold_forces) {
  if (f.is_none()) return 1.0;
  if (!hold_forces) fail("hold_fraction needs hold_forces");
  const double v = num(f, "hold_fraction");
  if (!(v > 0 && v <= 1)) fail("hold_fraction: expected a fraction in (0, 1]");
  return v;
}

// ---- plans ------------------------------------------------------------------------------------------

struct PyPlan {
  std::shared_ptr<const Robot> robot;  // the robot the plan was made for (its trajectory points to it)
  Plan p;
  double payload = 0, dt = 0.01;
};

PlanOptions plan_options(const std::string& law_s, const py::object& T, const py::object& phi_law, const py::object& mu, double payload,
                         double dt, bool hold_forces, const py::object& hold_fraction) {
  PlanOptions o;
  o.law = law_of(law_s);
  if (!phi_law.is_none()) {
    if (o.law != Law::line_cubic && o.law != Law::line_soft) fail("phi_law: only the line laws (line-cubic, line-soft) take an end tilt law");
    const std::string pl = py::str(phi_law);
    if (pl == "eq17") o.phi_law = PhiLaw::eq17;
    else if (pl == "positioning") o.phi_law = PhiLaw::positioning;
    else fail("phi_law: expected eq17 or positioning, got '" + pl + "'");
  }
  if (!mu.is_none()) {
    if (o.phi_law != PhiLaw::eq17) fail("mu needs phi_law eq17");
    o.mu = num(mu, "mu");
    if (!std::isfinite(o.mu)) fail("mu: expected a finite number");
    if (o.mu <= -12) fail("mu: expected a value > -12 (phi(T) = 12 phi0 / (12 + mu))");
  }
  o.T = duration_of(T, o.law);
  o.payload = payload_of(payload);
  if (!(dt >= 1e-4 && dt <= 10)) fail("dt: expected a step in [1e-4, 10] s");
  if (o.T && *o.T / dt > 1e6) fail("dt: T / dt must be at most 1e6 samples");
  o.dt = dt;
  o.hold_forces = hold_forces;
  o.hold_fraction = hold_fraction_of(hold_fraction, hold_forces);
  return o;
}

// the robot a move is planned for to be run (2.5 mm inside the ranges, where the DCU's soft limits begin)
std::shared_ptr<const Robot> executable(const PyRobot& self, const char* what) {
  auto rx = host::executable_robot(*self);
  if (!rx) fail(std::string(what) + ": ", rx.error());
  return std::make_shared<const Robot>(*rx);
}

PyPlan do_plan(const PyRobot& self, const py::object& l0_, const py::object& to_, const std::string& law, const py::object& T,
               const py::object& phi_law, const py::object& mu, double payload, double dt, bool hold_forces, const py::object& hold_fraction,
               const py::object& lengths, bool find_least_T, bool figures, bool for_dcu) {
  PlanOptions o = plan_options(law, T, phi_law, mu, payload, dt, hold_forces, hold_fraction);
  o.find_least_T = find_least_T;
  o.figures = figures;
  const Lengths l0 = one_lengths(l0_, "plan: l0");
  Vec3 to = Vec3::Zero();
  if (!lengths.is_none()) {
    if (!to_.is_none()) fail("plan: give one of to and lengths");
    o.end_lengths = one_lengths(lengths, "plan: lengths");
  } else {
    if (to_.is_none()) fail("plan: give the target, to = (x, y, z), or lengths");
    to = one_point(to_, "plan: to");
  }
  PyPlan out;
  out.robot = for_dcu ? executable(self, "plan") : self.r;
  out.payload = o.payload, out.dt = o.dt;
  std::optional<Outcome<Plan>> p;
  {
    py::gil_scoped_release nogil;
    p.emplace(plan(*out.robot, l0, to, o));
  }
  if (!*p) fail("plan: ", p->error());
  out.p = std::move(p->value());
  return out;
}

Trajectory retimed(const Robot& r, const Plan& p, double T) {
  switch (p.law) {
    case Law::link_sine: return Trajectory::link_space(r, p.l0, p.lk, T);
    case Law::line_cubic:
    case Law::line_soft: return Trajectory::line(r, p.law, p.q0, p.qk, T);
    default: fail(std::string("certify: T: the ") + law_name(p.law) + " law's timing is its own: leave T out");
  }
}

// ---- the closed loop --------------------------------------------------------------------------------

// simulate_closed_loop is not reentrant (the DCU core lives in static storage, as on the unit)
std::mutex g_sim_mutex;

struct PySim {
  PyPlan plan;
  std::shared_ptr<const Robot> robot;
  sim::SimResult res;
  sim::SimOptions so;
};


py::object or_none(double v) { return v >= 0 ? py::object(py::float_(v)) : py::object(py::none()); }

// the tool's `simulate --json` object
py::dict sim_dict(const PySim& s) {
  const auto& r = s.res;
  const Plan& p = s.plan.p;
  py::list faults;
  for (const auto& f : r.faults) {
    py::dict d;
    d["kind"] = sim::fault_name(f.fault.kind);
    d["link"] = f.fault.link;
    d["t"] = f.fault.t;
    d["t_safe"] = or_none(f.t_safe);
    d["time_to_safe_state"] = f.t_safe >= 0 ? py::object(py::float_(f.t_safe - f.fault.t)) : py::object(py::none());
    d["t_stopped"] = or_none(f.t_stopped);
    d["status"] = f.status;
    d["t_driven"] = or_none(f.t_driven);
    d["time_driven_to_safe_state"] =
        f.t_safe >= 0 && f.t_driven >= 0 ? py::object(py::float_(f.t_safe - std::max(f.t_driven, f.fault.t))) : py::object(py::none());
    faults.append(d);
  }
  py::dict j;
  j["law"] = law_name(p.law);
  j["T"] = p.T;
  j["plan_feasible"] = p.analysis.feasible;
  j["refused"] = r.refused;
  j["contour_error_max"] = r.contour_max;
  j["contour_error_rms"] = r.contour_rms;
  j["final_error"] = r.final_error;
  j["link_error_max"] = py::cast(std::vector<double>(std::begin(r.link_error_max), std::end(r.link_error_max)));
  j["link_error_rms"] = py::cast(std::vector<double>(std::begin(r.link_error_rms), std::end(r.link_error_rms)));
  j["t_done"] = or_none(r.t_done);
  j["faults"] = faults;
  j["commands_outside_limits"] = r.commands_outside_limits;
  j["final_status"] = r.final_status;
  j["contour_control"] = s.so.contour;
  j["dcu_precision"] = s.so.single_precision ? "float" : "double";
  j["yaw"] = r.yaw;
  j["world_final"] = vec(r.world_final);
  return j;
}

// a closed-loop table: one row a record (or telemetry sample), by the row function the tool's CSV uses
template <class Records, class RowOf>
Arr rows_array(const Records& recs, size_t width, RowOf row_of) {
  Arr a(std::vector<ssize_t>{static_cast<ssize_t>(recs.size()), static_cast<ssize_t>(width)});
  double* p = a.mutable_data();
  for (const auto& x : recs) {
    const auto row = row_of(x);
    p = std::copy(row.begin(), row.end(), p);
  }
  return a;
}

// the measured move in the trajectory's columns (what `simulate --csv` writes, at full precision)
Arr sim_records(const PySim& s) { return rows_array(s.res.records, trajectory_columns().size(), sim::measured_row); }
// program against measured (`simulate --compare`)
Arr sim_compare(const PySim& s) { return rows_array(s.res.records, sim::compare_columns().size(), sim::compare_row); }
// the DCU's telemetry (`simulate --telemetry`)
Arr sim_telemetry(const PySim& s) { return rows_array(s.res.telemetry, host::telemetry_columns().size(), host::telemetry_cells); }

// the columns of one of the tool's tables, by the names a Table carries
const Columns* columns_named(const std::vector<std::string>& names) {
  for (const Columns* c : {&trajectory_columns(), &sim::compare_columns(), &host::telemetry_columns()}) {
    if (c->size() != names.size()) continue;
    bool same = true;
    for (size_t j = 0; j < names.size(); ++j) same = same && (*c)[j].name == names[j];
    if (same) return c;
  }
  return nullptr;
}

// Table.to_csv's text: the tool's own writer and precision policy (io/csv.hpp)
std::string table_csv(const std::vector<std::string>& names, const py::object& array) {
  const Columns* c = columns_named(names);
  if (!c) fail("to_csv: not one of the tool's tables (trajectory, compare, telemetry): its precision is unknown");
  const Rows in = rows_of(array, int(c->size()), "to_csv: array");
  std::vector<double> cells(in.p, in.p + in.n * ssize_t(c->size()));
  auto text = io::csv_text(*c, cells);
  if (!text) fail(text.error().message);
  return *text;
}

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string w;
  while (std::getline(in, w, ',')) out.push_back(w);
  return out;
}

// ---- vectorised kinematics and dynamics ----------------------------------------------------------------

py::object ik(const PyRobot& self, const py::object& q, bool return_mask) {
  const Rows in = rows_of(q, 4, "ik: q");
  if (in.single && !finite_row(in.p, 4)) fail("ik: q: expected finite numbers");
  Arr out = out_like(in, 4);
  double* o = out.mutable_data();
  std::vector<char> ok(in.n, 0);
  {
    py::gil_scoped_release nogil;
    const Robot& r = *self;
    for (ssize_t i = 0; i < in.n; ++i) {
      const double* v = in.row(i);
      const Pose p = pose_of(v);
      const Lengths l = inverse_kinematics(r, p);
      std::copy(l.begin(), l.end(), o + 4 * i);
      if (return_mask) ok[i] = finite_row(v, 4) && check_limits(r, p, l).empty();
    }
  }
  if (!return_mask) return out;
  return py::make_tuple(out, mask_like(in, ok));
}

py::object fk(const PyRobot& self, const py::object& l, const std::string& branch, bool return_mask) {
  const Branch b = parse_branch(branch, "fk: branch");
  const Rows in = rows_of(l, 4, "fk: l");
  if (in.single && !finite_row(in.p, 4)) fail("fk: l: expected finite numbers");
  Arr out = out_like(in, 4);
  double* o = out.mutable_data();
  std::vector<char> ok(in.n, 0);
  std::optional<Error> first;
  {
    py::gil_scoped_release nogil;
    const Robot& r = *self;
    for (ssize_t i = 0; i < in.n; ++i) {
      const double* v = in.row(i);
      double* w = o + 4 * i;
      auto q = finite_row(v, 4) ? forward_kinematics(r, lengths_of(v), b) : Outcome<Pose>(Error{Error::Code::invalid_argument, "expected finite lengths"});
      if (q) {
        w[0] = q->p_OM.x(), w[1] = q->p_OM.y(), w[2] = q->p_OM.z(), w[3] = q->phi;
        ok[i] = 1;
      } else {
        w[0] = w[1] = w[2] = w[3] = kNaN;
        if (!first) first = q.error();
      }
    }
  }
  if (in.single && first) fail("fk: ", *first);
  if (!return_mask) return out;
  return py::make_tuple(out, mask_like(in, ok));
}

// rows of two inputs, one of which may be a single row for all of the other's
template <class F>
py::object pairwise(const Rows& a, const Rows& b, const std::string& what, bool return_mask, F&& f) {
  if (!a.single && !b.single && a.n != b.n) fail(what + fmt(": %zd rows against %zd", a.n, b.n));
  const ssize_t n = a.single ? b.n : a.n;
  const bool single = a.single && b.single;
  Arr out = single ? Arr(std::vector<ssize_t>{4}) : Arr(std::vector<ssize_t>{n, 4});
  double* o = out.mutable_data();
  std::vector<char> ok(n, 0);
  std::optional<Error> first;
  {
    py::gil_scoped_release nogil;
    for (ssize_t i = 0; i < n; ++i) {
      const double* x = a.single ? a.p : a.row(i);
      const double* y = b.single ? b.p : b.row(i);
      double* w = o + 4 * i;
      Outcome<Vec4> v = finite_row(x, 4) && finite_row(y, 4) ? f(x, y) : Outcome<Vec4>(Error{Error::Code::invalid_argument, "expected finite numbers"});
      if (v) {
        for (int k = 0; k < 4; ++k) w[k] = (*v)[k];
        ok[i] = 1;
      } else {
        w[0] = w[1] = w[2] = w[3] = kNaN;
        if (!first) first = v.error();
      }
    }
  }
  if (single && first) fail(what + ": ", *first);
  if (!return_mask) return out;
  Rows shape;
  shape.single = single, shape.n = n;
  return py::make_tuple(out, mask_like(shape, ok));
}

}  // namespace

PYBIND11_MODULE(_tripod, m) {
  m.doc() = "tripod's core, io and simulator (the binding); import tripod, not this";
  m.attr("__version__") = TRIPOD_VERSION;

  g_error = PyErr_NewExceptionWithDoc("tripod.Error",
                                      "An error of tripod: its message is the one line the tool prints; .code names its kind "
                                      "(invalid_argument, invalid_robot, not_assemblable, singular, not_reachable, internal; "
                                      "a station's answer: its code word, with .status the HTTP status)",
                                      PyExc_ValueError, nullptr);
  m.attr("Error") = py::handle(g_error);
  py::register_exception_translator([](std::exception_ptr e) {
    try {
      if (e) std::rethrow_exception(e);
    } catch (const TripodError& x) {
      py::object inst = py::reinterpret_borrow<py::object>(g_error)(x.what());
      inst.attr("code") = x.code;
      inst.attr("status") = py::none();
      PyErr_SetObject(g_error, inst.ptr());
    }
  });

  m.attr("TRAJECTORY_COLUMNS") = py::cast(split(io::csv_header(trajectory_columns())));
  m.attr("COMPARE_COLUMNS") = py::cast(split(io::csv_header(sim::compare_columns())));
  m.attr("TELEMETRY_COLUMNS") = py::cast(split(io::csv_header(host::telemetry_columns())));
  m.def("_table_csv", &table_csv, py::arg("columns"), py::arg("array"),
        "The CSV text of one of the tool's tables, by its column names, in the tool's precision policy.");
  m.def("paper_spec", [] { return spec_dict(paper_spec()); }, "The paper's machine (config/paper.yaml) as the keyword arguments of Robot.");

  py::class_<PyRobot>(m, "Robot", "A validated robot (immutable). Robot(**kw): the paper's machine with these parameters changed.")
      .def(py::init([](py::kwargs kw) { return make(apply(paper_spec(), kw)); }))
      .def_static(
          "from_file",
          [](const std::string& path, std::optional<bool> hinge_limits) { return checked(io::load_robot(path), path, hinge_limits); },
          py::arg("path"), py::arg("hinge_limits") = py::none(),
          "A robot file (YAML), validated as the tool loads it; hinge_limits=False as --no-hinge-limits")
      .def_static(
          "from_yaml",
          [](const std::string& text, const std::string& name, std::optional<bool> hinge_limits) {
            return checked(io::parse_robot(text, name), name, hinge_limits);
          },
          py::arg("text"), py::arg("name") = "<yaml>", py::arg("hinge_limits") = py::none())
      .def("replace", [](const PyRobot& self, py::kwargs kw) { return make(apply(self.r->spec, kw)); },
           "A new robot: this one with these parameters changed")
      .def_property_readonly("spec", [](const PyRobot& self) { return spec_dict(self.r->spec); })
      .def_property_readonly("name", [](const PyRobot& self) { return self.r->spec.name; })
      .def_property_readonly("phi_range", [](const PyRobot& self) { return py::make_tuple(self.r->phi_range.min, self.r->phi_range.max); })
      .def_property_readonly("phi_range_lengths",
                             [](const PyRobot& self) { return py::make_tuple(self.r->phi_range_lengths.min, self.r->phi_range_lengths.max); })
      .def_property_readonly("OD", [](const PyRobot& self) { return self.r->R_DK; })
      .def_property_readonly("psi", [](const PyRobot& self) { return self.r->psi; })
      .def_property_readonly("length_ranges", [](const PyRobot& self) {
        py::list a;
        for (const auto& rg : self.r->spec.length) a.append(py::make_tuple(rg.min, rg.max));
        return a;
      })
      .def("__repr__", [](const PyRobot& self) { return "<tripod.Robot '" + self.r->spec.name + "'>"; })

      // kinematics
      .def("ik", &ik, py::arg("q"), py::arg("return_mask") = false,
           "Inverse kinematics, eq. 1: poses (x, y, z, phi), shape (4,) or (N, 4) -> lengths of the same shape. "
           "return_mask: also whether each pose is within every limit (lengths, hinges, assembly).")
      .def("fk", &fk, py::arg("l"), py::arg("branch") = "working", py::arg("return_mask") = false,
           "Forward kinematics, eq. 2: lengths, shape (4,) or (N, 4) -> poses. Lengths no configuration realises: "
           "one raises tripod.Error, a row of many is NaN. return_mask: also which rows were assembled.")
      .def(
          "within_limits",
          [](const PyRobot& self, const py::object& q) -> py::object {
            const Rows in = rows_of(q, 4, "within_limits: q");
            std::vector<char> ok(in.n, 0);
            {
              py::gil_scoped_release nogil;
              for (ssize_t i = 0; i < in.n; ++i) ok[i] = finite_row(in.row(i), 4) && check_limits(*self, pose_of(in.row(i))).empty();
            }
            return mask_like(in, ok);
          },
          py::arg("q"), "Whether each pose is within every limit (the strict check, check_limits)")
      .def(
          "violations", [](const PyRobot& self, const py::object& q) { return violations(check_limits(*self, one_pose(q, "violations: q"))); },
          py::arg("q"), "The limits one pose breaks, as the tool's JSON lists them")
      .def(
          "ik_info",
          [](const PyRobot& self, const py::object& qa) {
            const Pose q = one_pose(qa, "ik: q");
            const Lengths l = inverse_kinematics(*self, q);
            const auto vs = check_limits(*self, q, l);
            py::dict j;
            j["l"] = lens(l);
            j["within_limits"] = vs.empty();
            j["violations"] = violations(vs);
            j["singularity"] = singularity_dict(singularity(*self, q));
            j["branch"] = branch_name(branch_of(*self, q));
            return j;
          },
          py::arg("q"), "One pose's inverse kinematics as `tripod --json ik` answers")
      .def(
          "fk_info",
          [](const PyRobot& self, const py::object& la, const std::string& branch) {
            const Lengths l = one_lengths(la, "fk: l");
            auto q = forward_kinematics(*self, l, parse_branch(branch, "fk: branch"));
            if (!q) fail("fk: ", q.error());
            const auto vs = check_limits(*self, *q, l);
            py::dict j;
            j["x"] = q->p_OM.x(), j["y"] = q->p_OM.y(), j["z"] = q->p_OM.z(), j["phi"] = q->phi;
            j["branch"] = branch;
            j["within_limits"] = vs.empty();
            j["violations"] = violations(vs);
            j["singularity"] = singularity_dict(singularity(*self, *q));
            return j;
          },
          py::arg("l"), py::arg("branch") = "working", "One set of lengths' forward kinematics as `tripod --json fk` answers")
      .def(
          "jacobian",
          [](const PyRobot& self, const py::object& q) -> py::object {
            const Rows in = rows_of(q, 4, "jacobian: q");
            Arr out = in.single ? Arr(std::vector<ssize_t>{4, 4}) : Arr(std::vector<ssize_t>{in.n, 4, 4});
            double* o = out.mutable_data();
            {
              py::gil_scoped_release nogil;
              for (ssize_t i = 0; i < in.n; ++i) {
                const Mat4 J = jacobian(*self, pose_of(in.row(i)));
                for (int a = 0; a < 4; ++a)
                  for (int b = 0; b < 4; ++b) o[16 * i + 4 * a + b] = J(a, b);
              }
            }
            return out;
          },
          py::arg("q"), "J = dl/dq at each pose, (4, 4) or (N, 4, 4)")
      .def(
          "singularity", [](const PyRobot& self, const py::object& q) { return singularity_dict(singularity(*self, one_pose(q, "singularity: q"))); },
          py::arg("q"))

      // dynamics, eq. 3
      .def(
          "inverse_dynamics",
          [](const PyRobot& self, const py::object& q, const py::object& qdd, double payload, bool return_mask) {
            payload_of(payload);
            const Rows a = rows_of(q, 4, "dynamics: q"), b = rows_of(qdd, 4, "dynamics: qdd");
            const Robot& r = *self;
            return pairwise(a, b, "dynamics", return_mask, [&](const double* x, const double* y) {
              return inverse_dynamics(r, pose_of(x), Vec4(y[0], y[1], y[2], y[3]), payload);
            });
          },
          py::arg("q"), py::arg("qdd"), py::arg("payload") = 0.0, py::arg("return_mask") = false,
          "Link forces F [N] that give accelerations qdd at poses q (eq. 3); either may be one row for all. "
          "A singular pose: one raises tripod.Error, a row of many is NaN.")
      .def(
          "forward_dynamics",
          [](const PyRobot& self, const py::object& q, const py::object& F, double payload, bool return_mask) {
            payload_of(payload);
            const Rows a = rows_of(q, 4, "dynamics: q"), b = rows_of(F, 4, "dynamics: F");
            const Robot& r = *self;
            return pairwise(a, b, "dynamics", return_mask, [&](const double* x, const double* y) {
              return forward_dynamics_checked(r, pose_of(x), Vec4(y[0], y[1], y[2], y[3]), payload);
            });
          },
          py::arg("q"), py::arg("F"), py::arg("payload") = 0.0, py::arg("return_mask") = false,
          "Accelerations qdd from link forces F [N] at poses q (eq. 3), checked as `tripod dynamics --F`")

      // the service area
      .def(
          "contains",
          [](const PyRobot& self, const py::object& points, const py::object& phi, const std::string& branch) {
            const PhiChoice ph = phi_of(phi);
            const auto rb = on_branch(self, branch);
            const Rows in = rows_of(points, 3, "contains: points");
            std::vector<char> ok(in.n, 0);
            {
              py::gil_scoped_release nogil;
              for (ssize_t i = 0; i < in.n; ++i) {
                const double* v = in.row(i);
                ok[i] = finite_row(v, 3) && contains(*rb, Vec3(v[0], v[1], v[2]), ph);
              }
            }
            return mask_like(in, ok);
          },
          py::arg("points"), py::arg("phi") = py::none(), py::arg("branch") = "working",
          "Whether the service area (at one tilt phi, or over every tilt) holds each point, shape (3,) or (N, 3)")
      .def(
          "classify",
          [](const PyRobot& self, const py::object& point, const py::object& phi, const std::string& branch) {
            const PhiChoice ph = phi_of(phi);
            const auto rb = on_branch(self, branch);
            const Vec3 p = one_point(point, "classify: point");
            Membership mb;
            {
              py::gil_scoped_release nogil;
              mb = classify(*rb, p, ph);
            }
            py::dict j;
            j["inside"] = mb.inside;
            j["reasons"] = violations(mb.reasons);
            j["at_phi"] = mb.phi;
            j["phi_out_of_range"] = mb.phi_out_of_range;
            return j;
          },
          py::arg("point"), py::arg("phi") = py::none(), py::arg("branch") = "working",
          "One point's membership and, outside, why (as `workspace --contains`)")
      .def(
          "volume",
          [](const PyRobot& self, const py::object& phi, int n, const std::string& branch) {
            const PhiChoice ph = phi_of(phi);
            if (n < 8 || n > 2048) fail("n: expected 8 to 2048 cells per axis");
            const auto rb = on_branch(self, branch);
            VolumeResult vr;
            {
              py::gil_scoped_release nogil;
              vr = volume(*rb, ph, n);
            }
            py::dict j, bounds;
            bounds["min"] = vec(vr.min), bounds["max"] = vec(vr.max);
            j["volume_m3"] = vr.volume;
            j["error_estimate_m3"] = vr.error_estimate;
            j["grid"] = vr.n;
            j["bounds"] = bounds;
            j["phi"] = ph ? py::object(py::float_(*ph)) : py::object(py::none());
            j["phi_range"] = py::make_tuple(self.r->phi_range.min, self.r->phi_range.max);
            j["branch"] = branch;
            return j;
          },
          py::arg("phi") = py::none(), py::arg("n") = 256, py::arg("branch") = "working",
          "The service area's volume [m^3] with its error estimate and bounds (as `tripod --json workspace`)")
      .def(
          "nearest_point",
          [](const PyRobot& self, const py::object& point, const py::object& phi) {
            const PhiChoice ph = phi_of(phi);
            const Vec3 p = one_point(point, "nearest_point: point");
            std::optional<Outcome<Vec3>> n;
            {
              py::gil_scoped_release nogil;
              n.emplace(nearest_point(*self, p, ph));
            }
            if (!*n) fail("nearest_point: ", n->error());
            Arr out(std::vector<ssize_t>{3});
            std::copy(n->value().data(), n->value().data() + 3, out.mutable_data());
            return out;
          },
          py::arg("point"), py::arg("phi") = py::none(), "The reachable point nearest to a point (itself when reachable)")
      .def(
          "section",
          [](const PyRobot& self, const std::string& axis, double value, const py::object& phi, int n, const std::string& branch) {
            if (axis != "x" && axis != "y" && axis != "z") fail("section: axis: expected x, y or z");
            if (!std::isfinite(value)) fail("section: value: expected a finite number");
            if (n < 8 || n > 2048) fail("section: n: expected 8 to 2048");
            const PhiChoice ph = phi_of(phi);
            const auto rb = on_branch(self, branch);
            Section s;
            {
              py::gil_scoped_release nogil;
              s = section(*rb, ph, axis[0], value, n);
            }
            py::list curves;
            for (const auto& c : s.curves) {
              Arr a(std::vector<ssize_t>{static_cast<ssize_t>(c.size()), 3});
              double* p = a.mutable_data();
              for (const auto& v : c) *p++ = v.x(), *p++ = v.y(), *p++ = v.z();
              curves.append(a);
            }
            return curves;
          },
          py::arg("axis"), py::arg("value"), py::arg("phi") = py::none(), py::arg("n") = 200, py::arg("branch") = "working",
          "A planar section's boundary: a list of (K, 3) polylines (closed ones repeat their first point)")
      .def(
          "position",
          [](const PyRobot& self, const py::object& l0a, const py::object& toa) {
            const Lengths l0 = one_lengths(l0a, "position: l0");
            const Vec3 target = one_point(toa, "position: to");
            auto q0 = forward_kinematics(*self, l0);
            if (!q0) fail("position: l0: ", q0.error());
            std::optional<Outcome<Positioning>> p;
            {
              py::gil_scoped_release nogil;
              p.emplace(position(*self, l0, target));
            }
            if (!*p) fail("position: ", p->error());
            const Positioning& ps = p->value();
            std::string reason;
            for (const auto& v : ps.reasons) reason += (reason.empty() ? "" : "; ") + describe(v);
            py::dict j, start;
            j["reachable"] = ps.reachable;
            j["phi"] = ps.pose.phi;
            j["l"] = lens(ps.l);
            j["reason"] = reason;
            j["reasons"] = violations(ps.reasons);
            j["nearest"] = vec(ps.nearest);
            j["cost"] = ps.cost;
            j["configuration_for"] = ps.reachable ? "target" : "nearest";
            start["p_OM"] = vec(q0->p_OM), start["phi"] = q0->phi;
            j["start"] = start;
            if (!ps.reachable) j["reason_phi"] = ps.reason_phi;
            return j;
          },
          py::arg("l0"), py::arg("to"), "Optimal positioning, eq. 4, as `tripod --json position` answers")
      .def(
          "farthest_holdable",
          [](const PyRobot& self, const py::object& l0a, const py::object& froma, const py::object& toa, double payload, double fraction,
             bool for_dcu) -> py::object {
            const Lengths l0 = one_lengths(l0a, "farthest_holdable: l0");
            const Vec3 from = one_point(froma, "farthest_holdable: from"), to = one_point(toa, "farthest_holdable: to");
            payload_of(payload);
            if (!(fraction > 0 && fraction <= 1)) fail("farthest_holdable: fraction: expected a fraction in (0, 1]");
            const auto r = for_dcu ? executable(self, "farthest_holdable") : self.r;
            std::optional<Vec3> p;
            {
              py::gil_scoped_release nogil;
              p = farthest_holdable(*r, l0, from, to, payload, fraction);
            }
            if (!p) return py::none();
            Arr out(std::vector<ssize_t>{3});
            std::copy(p->data(), p->data() + 3, out.mutable_data());
            return out;
          },
          py::arg("l0"), py::arg("from_point"), py::arg("to"), py::arg("payload") = 0.0, py::arg("fraction") = 1.0, py::arg("for_dcu") = false,
          "The point of the segment from_point -> to farthest along it that the machine reaches and holds at rest with payload "
          "(its static forces within fraction of force_max); None when none is. The demo's nearest feasible case.")

      // planning
      .def("plan", &do_plan, py::arg("l0"), py::arg("to") = py::none(), py::kw_only(), py::arg("law") = "link-sine", py::arg("T") = py::none(),
           py::arg("phi_law") = py::none(), py::arg("mu") = py::none(), py::arg("payload") = 0.0, py::arg("dt") = 0.01,
           py::arg("hold_forces") = false, py::arg("hold_fraction") = py::none(), py::arg("lengths") = py::none(),
           py::arg("find_least_T") = true, py::arg("figures") = true, py::arg("for_dcu") = false,
           "Plans a move from lengths l0 to the point `to` (or to exactly `lengths`), as `tripod plan`. T: seconds, or None / "
           "'auto' for the least feasible. for_dcu: for the robot with its ranges pulled in by the DCU's soft margin, "
           "as simulate and the station plan.")
      .def(
          "simulate",
          [](const PyRobot& self, const py::object& l0a, const py::object& toa, const std::string& law, const py::object& T, double payload,
             long long seed, const std::vector<std::string>& faults, const std::map<int, double>& slow, double yaw, bool contour, bool single_precision,
             const py::object& start, bool hold_forces, const py::object& hold_fraction) {
            PlanOptions o;
            o.law = law_of(law);
            o.T = duration_of(T, o.law);
            sim::SimOptions so;
            o.payload = so.payload = payload_of(payload);
            if (seed < 0 || seed > 4000000000LL) fail("seed: expected a whole number >= 0");
            so.seed = static_cast<unsigned>(seed);
            so.contour = contour;
            so.single_precision = single_precision;
            if (!(std::abs(yaw) <= 3.1)) fail("yaw: expected an angle within +-3.1 rad");
            so.platform_target = yaw;
            for (const auto& f : faults) {
              const auto parsed = sim::parse_fault(f);
              if (!parsed)
                fail("faults: expected KIND:LINK@T (KIND sensor-open, sensor-short, stall, overload) or lost-commands@T, got '" + f + "'");
              if (parsed->kind == sim::Fault::Kind::turntable || parsed->kind == sim::Fault::Kind::epos_line)
                fail("faults: " + f + " needs the turntable's EPOS, which simulate does not model (tripod dcu-sim does)");
              so.faults.push_back(*parsed);
            }
            for (const auto& [link, newtons] : slow) {
              if (link < 1 || link > 4 || !(newtons >= 0) || !std::isfinite(newtons)) fail("slow: expected {LINK: NEWTONS}, LINK 1..4, NEWTONS >= 0");
              so.extra_load[link - 1] = newtons;
            }
            o.hold_forces = hold_forces;
            o.hold_fraction = hold_fraction_of(hold_fraction, hold_forces);
            if (!start.is_none()) so.start = one_lengths(start, "simulate: start");
            o.find_least_T = false;
            const Lengths l0 = one_lengths(l0a, "simulate: l0");
            const Vec3 to = one_point(toa, "simulate: to");
            PySim s;
            s.so = so;
            s.robot = self.r;
            s.plan.robot = executable(self, "simulate");
            s.plan.payload = o.payload, s.plan.dt = o.dt;
            std::optional<Outcome<Plan>> p;
            {
              py::gil_scoped_release nogil;
              p.emplace(plan(*s.plan.robot, l0, to, o));
            }
            if (!*p) fail("simulate: ", p->error());
            s.plan.p = std::move(p->value());
            if (s.plan.p.verdict == Plan::Verdict::no_duration)
              fail("simulate: " + s.plan.p.least_T_note + std::string(o.law == Law::fastest ? "" : " (give T to simulate a move of that duration)"));
            std::optional<Outcome<sim::SimResult>> res;
            {
              py::gil_scoped_release nogil;
              std::lock_guard<std::mutex> lock(g_sim_mutex);
              res.emplace(sim::simulate_closed_loop(*self, s.plan.p.trajectory, so));
            }
            if (!*res) fail("simulate: ", res->error());
            s.res = std::move(res->value());
            return s;
          },
          py::arg("l0"), py::arg("to"), py::kw_only(), py::arg("law") = "link-sine", py::arg("T") = py::none(), py::arg("payload") = 0.0,
          py::arg("seed") = 1, py::arg("faults") = std::vector<std::string>{}, py::arg("slow") = std::map<int, double>{}, py::arg("yaw") = 0.0,
          py::arg("contour") = true, py::arg("single_precision") = true, py::arg("start") = py::none(), py::arg("hold_forces") = false,
          py::arg("hold_fraction") = py::none(),
          "A planned move through the host, the DCU core, the drives, the mechanism and the sensors, as `tripod simulate`");

  py::class_<PyPlan>(m, "Plan", "A planned move (Robot.plan): its verdict, figures, certificate and trajectory")
      .def("to_dict", [](const PyPlan& s) { return plan_dict(s.p); }, "The plan as `tripod --json plan` prints it")
      .def_property_readonly("analysis", [](const PyPlan& s) { return analysis_dict(s.p.analysis); })
      .def_property_readonly("certificate", [](const PyPlan& s) { return certificate_dict(s.p.certificate); })
      .def_property_readonly("feasible", [](const PyPlan& s) { return s.p.analysis.feasible; })
      .def_property_readonly("law", [](const PyPlan& s) { return std::string(law_name(s.p.law)); })
      .def_property_readonly("verdict", [](const PyPlan& s) { return std::string(verdict_name(s.p.verdict)); },
                             "\"feasible\", \"infeasible\" (a limit broken at T) or \"no_duration\" (none certified; T is None)")
      .def_property_readonly("reasons", [](const PyPlan& s) { return s.p.reasons; },
                             "One line each: why it is not feasible, or how T was found")
      .def_property_readonly("T", [](const PyPlan& s) {
        return s.p.verdict != Plan::Verdict::no_duration ? py::object(py::float_(s.p.T)) : py::object(py::none());
      })
      .def_property_readonly("T_auto", [](const PyPlan& s) { return s.p.T_auto; })
      .def_property_readonly("least_T", [](const PyPlan& s) { return opt(s.p.least_T); })
      .def_property_readonly("least_T_note", [](const PyPlan& s) { return s.p.least_T_note; })
      .def_property_readonly("target_reachable", [](const PyPlan& s) { return s.p.target_reachable; })
      .def_property_readonly("payload", [](const PyPlan& s) { return s.payload; })
      .def_property_readonly("dt", [](const PyPlan& s) { return s.dt; })
      .def_property_readonly("l0", [](const PyPlan& s) { return Arr(4, s.p.l0.data()); })
      .def_property_readonly("lk", [](const PyPlan& s) { return Arr(4, s.p.lk.data()); })
      .def_property_readonly("q0", [](const PyPlan& s) {
        const double v[4] = {s.p.q0.p_OM.x(), s.p.q0.p_OM.y(), s.p.q0.p_OM.z(), s.p.q0.phi};
        return Arr(4, v);
      })
      .def_property_readonly("qk", [](const PyPlan& s) {
        const double v[4] = {s.p.qk.p_OM.x(), s.p.qk.p_OM.y(), s.p.qk.p_OM.z(), s.p.qk.phi};
        return Arr(4, v);
      })
      .def_property_readonly("robot", [](const PyPlan& s) { return PyRobot{s.robot}; }, "The robot the move was planned for")
      .def(
          "_table",
          [](const PyPlan& s, const py::object& dt_) {
            if (s.p.verdict == Plan::Verdict::no_duration) fail("plan: " + s.p.least_T_note + ": no trajectory");
            const double dt = dt_.is_none() ? s.dt : num(dt_, "dt");
            if (!(dt >= 1e-4 && dt <= 10)) fail("dt: expected a step in [1e-4, 10] s");
            if (s.p.T / dt > 1e6) fail("dt: T / dt must be at most 1e6 samples");
            io::Table t;
            {
              py::gil_scoped_release nogil;
              t = io::trajectory_table(*s.robot, s.p.trajectory, s.payload, dt);
            }
            return table_array(t);
          },
          py::arg("dt") = py::none())
      .def(
          "state",
          [](const PyPlan& s, double t) {
            if (!std::isfinite(t)) fail("state: t: expected a finite time");
            return motion_dict(s.p.trajectory.at(t));
          },
          py::arg("t"), "The move's state at time t: lengths, rates, accelerations, pose and its rates")
      .def(
          "certify",
          [](const PyPlan& s, const py::object& T, const py::object& payload_, int initial, double min_width, int max_intervals, double tolerance) {
            if (s.p.verdict == Plan::Verdict::no_duration && T.is_none()) fail("certify: " + s.p.least_T_note + ": give T");
            const double payload = payload_.is_none() ? s.payload : payload_of(num(payload_, "payload"));
            CertifyOptions co;
            if (initial < 1 || initial > 4096) fail("certify: initial: expected 1 to 4096 sub-intervals");
            if (!(min_width > 0 && min_width < 1)) fail("certify: min_width: expected a width in (0, 1)");
            if (max_intervals < 1) fail("certify: max_intervals: expected at least 1");
            if (!(tolerance >= 0 && tolerance < 1)) fail("certify: tolerance: expected a value in [0, 1)");
            co.initial = initial, co.min_width = min_width, co.max_intervals = max_intervals, co.tolerance = tolerance;
            std::optional<Trajectory> tr;
            if (!T.is_none()) {
              const double v = num(T, "T");
              if (!(v >= kMinDuration && v <= kMaxDuration)) fail("certify: T: expected a duration in [1e-3, 1e4] s");
              tr = retimed(*s.robot, s.p, v);
            }
            std::optional<Outcome<Certificate>> c;
            {
              py::gil_scoped_release nogil;
              c = certify(*s.robot, tr ? *tr : s.p.trajectory, payload, co);
            }
            if (!*c) fail("", c->error());
            return certificate_dict(**c);
          },
          py::arg("T") = py::none(), py::arg("payload") = py::none(), py::kw_only(), py::arg("initial") = 8, py::arg("min_width") = 1e-9,
          py::arg("max_intervals") = 200000, py::arg("tolerance") = 1e-12,
          "Certifies the move at every instant (certify.hpp); with T, the same path at that duration; with payload, carrying that")
      .def("__repr__", [](const PyPlan& s) {
        return fmt("<tripod.Plan %s, T = %s, %s>", law_name(s.p.law),
                   s.p.verdict != Plan::Verdict::no_duration ? fmt("%.3f s", s.p.T).c_str() : "none", verdict_name(s.p.verdict));
      });

  py::class_<PySim>(m, "Simulation", "A closed-loop run (Robot.simulate)")
      .def("to_dict", &sim_dict, "The run as `tripod --json simulate` prints it")
      .def_property_readonly("plan", [](const PySim& s) { return s.plan; }, "The program: the plan the DCU ran")
      .def("_records", &sim_records)
      .def("_compare", &sim_compare)
      .def("_telemetry", &sim_telemetry)
      .def_property_readonly("refused", [](const PySim& s) { return s.res.refused; })
      .def("__repr__", [](const PySim& s) {
        return fmt("<tripod.Simulation %s, contour error max %.3f mm, final %.3f mm>", law_name(s.plan.p.law), s.res.contour_max * 1e3,
                   s.res.final_error * 1e3);
      });
}
