// The MuJoCo export (tripod/io/mjcf.hpp) checked in MuJoCo itself: the model loads, has the expected
// joints and actuators, and at random states and forces its accelerations, tendon lengths and actuator
// moments are eq. 3's (forward_dynamics), the link lengths (inverse_kinematics) and J (jacobian).
#include "tripod/io/mjcf.hpp"

#include <gtest/gtest.h>
#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <string>

#include "test_util.hpp"
#include "tripod/dynamics.hpp"
#include "tripod/kinematics.hpp"

using namespace tripod;
using tripod::test::paper_robot;

namespace {

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// the text loaded by MuJoCo's own XML reader, through its virtual file system (no file on disk)
ModelPtr load(const std::string& xml, std::string* error = nullptr) {
  auto vfs = std::make_unique<mjVFS>();  // some 2 MB: not on the stack
  mj_defaultVFS(vfs.get());
  const char* name = "tripod.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) return nullptr;
  const int i = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[i], xml.data(), xml.size());
  char err[1000] = "";
  ModelPtr m(mj_loadXML(name, vfs.get(), err, sizeof err));
  mj_deleteVFS(vfs.get());
  if (error) *error = err;
  return m;
}

ModelPtr load_robot(const Robot& r, double payload) {
  const Outcome<std::string> xml = mjcf_model(r, payload);
  if (!xml) {
    ADD_FAILURE() << xml.error().message;
    return nullptr;
  }
  std::string err;
  ModelPtr m = load(*xml, &err);
  if (!m) ADD_FAILURE() << "MuJoCo did not load the model: " << err;
  return m;
}

int id(const mjModel* m, mjtObj type, const char* name) { return mj_name2id(m, type, name); }

// Worst disagreements over a set of random states
struct Worst {
  double qacc = 0;        // max_i |qacc_i - a_i| / s_i, s_i the size of the terms summed into a_i
  double qacc_plain = 0;  // max_i |qacc_i - a_i| / |a_i| (where |a_i| > 1e-3 s_i)
  double length = 0;      // max |ten_length - l| [m]
  double moment = 0;      // max |actuator_moment - J| (entry by entry; m for the tilt's column)
  double site = 0;        // max |site_xpos - p| for M and A [m]
  double qfrc = 0;        // max_i |qfrc_actuator_i - (J^T F)_i| / (|J|^T |F|)_i
  int states = 0;
};

// sets the state and forces, runs mj_forward and compares with the project's functions
void compare(const Robot& r, const mjModel* m, mjData* d, const Pose& q, const Vec4& qd, const Vec4& F,
             double payload, Worst& w) {
  const double qv[4] = {q.p_OM.x(), q.p_OM.y(), q.p_OM.z(), q.phi};
  for (int i = 0; i < 4; ++i) d->qpos[i] = qv[i], d->qvel[i] = qd[i], d->ctrl[i] = F[i];
  mj_forward(m, d);

  const Vec4 a = forward_dynamics(r, q, F, payload);
  const Mat4 J = jacobian(r, q);
  const Lengths l = inverse_kinematics(r, q);
  // the size of the terms that make a_i: Mq^-1 (|J|^T |F| + |G|)
  const double mM = r.spec.m + payload, IA = r.spec.m_A * r.spec.OA * r.spec.OA;
  const Vec4 terms = J.cwiseAbs().transpose() * F.cwiseAbs();
  const Vec4 G(0, 0, mM * r.spec.gravity, r.spec.m_A * r.spec.gravity * r.spec.OA * std::abs(std::sin(q.phi)));
  const Vec4 inv(1 / mM, 1 / mM, 1 / mM, 1 / IA);
  const Vec4 scale = inv.cwiseProduct(terms + G);
  const Vec4 jtf = J.transpose() * F;
  for (int i = 0; i < 4; ++i) {
    const double e = std::abs(d->qacc[i] - a[i]);
    w.qacc = std::max(w.qacc, e / scale[i]);
    if (std::abs(a[i]) > 1e-3 * scale[i]) w.qacc_plain = std::max(w.qacc_plain, e / std::abs(a[i]));
    w.length = std::max(w.length, std::abs(d->ten_length[i] - l[i]));
    w.qfrc = std::max(w.qfrc, std::abs(d->qfrc_actuator[i] - jtf[i]) / terms[i]);
    for (int j = 0; j < 4; ++j) w.moment = std::max(w.moment, std::abs(d->actuator_moment[4 * i + j] - J(i, j)));
  }
  const int sM = id(m, mjOBJ_SITE, "M"), sA = id(m, mjOBJ_SITE, "A");
  const Vec3 A = p_OA(r, q.phi);
  for (int k = 0; k < 3; ++k) {
    w.site = std::max(w.site, std::abs(d->site_xpos[3 * sM + k] - q.p_OM[k]));
    w.site = std::max(w.site, std::abs(d->site_xpos[3 * sA + k] - A[k]));
  }
  ++w.states;
}

// random states within the service area: rates up to 0.3 m/s and 0.3 rad/s; forces uniform within
// the actuators' limit, and every fourth state the forces that give a small acceleration (near
// equilibrium, where a is a small difference of large terms)
Worst random_states(const Robot& r, double payload, int count, unsigned seed) {
  Worst w;
  ModelPtr m = load_robot(r, payload);
  if (!m) return w;
  DataPtr d(mj_makeData(m.get()));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> rate(-0.3, 0.3), force(-r.spec.force_max, r.spec.force_max), acc(-0.5, 0.5);
  const std::vector<Pose> poses = tripod::test::sample_poses(r, count, seed);
  for (int k = 0; k < count; ++k) {
    const Pose& q = poses[k];
    const Vec4 qd(rate(rng), rate(rng), rate(rng), rate(rng));
    Vec4 F(force(rng), force(rng), force(rng), force(rng));
    if (k % 4 == 3) {
      const Outcome<Vec4> Fe = inverse_dynamics(r, q, Vec4(acc(rng), acc(rng), acc(rng), acc(rng)), payload);
      if (Fe) F = *Fe;
    }
    compare(r, m.get(), d.get(), q, qd, F, payload, w);
  }
  return w;
}

void print(const char* what, const Worst& w) {
  std::printf("%s: %d states: qacc worst %.3g of the terms' size (%.3g plain relative), tendon lengths %.3g m, "
              "moments %.3g, sites %.3g m, qfrc_actuator %.3g\n",
              what, w.states, w.qacc, w.qacc_plain, w.length, w.moment, w.site, w.qfrc);
}

void expect_agreement(const Worst& w, int count) {
  EXPECT_EQ(w.states, count);
  EXPECT_LE(w.qacc, 1e-9);
  EXPECT_LE(w.qacc_plain, 1e-9);
  EXPECT_LE(w.length, 1e-12);
  EXPECT_LE(w.moment, 1e-12);
  EXPECT_LE(w.site, 1e-12);
  EXPECT_LE(w.qfrc, 1e-12);
}

// a robot other than the paper's, so that no number of the paper's is built into the export
Robot other_robot() {
  RobotSpec s = paper_spec();
  s.name = "other <\"tripod\"> & -- co";
  s.OB = 0.41, s.OA = 0.68, s.OK = 0.62, s.DK = 0.17;
  s.m = 37.5, s.m_A = 44.25, s.gravity = 9.80665;
  const Outcome<Robot> r = make_robot(s);
  if (!r) ADD_FAILURE() << r.error().message;
  return r ? *r : paper_robot();
}

}  // namespace

TEST(Mjcf, LoadsWithTheFourActuatorsOnTheLinksAndTheFourJointsOfQ) {
  const Robot& r = paper_robot();
  ModelPtr m = load_robot(r, 15);
  ASSERT_TRUE(m);
  EXPECT_EQ(mj_version(), mjVERSION_HEADER);
  ASSERT_EQ(m->nq, 4);
  ASSERT_EQ(m->nv, 4);
  ASSERT_EQ(m->njnt, 4);
  const char* joints[4] = {"x", "y", "z", "phi"};
  const mjtJoint types[4] = {mjJNT_SLIDE, mjJNT_SLIDE, mjJNT_SLIDE, mjJNT_HINGE};
  for (int j = 0; j < 4; ++j) {
    ASSERT_EQ(id(m.get(), mjOBJ_JOINT, joints[j]), j) << joints[j];
    EXPECT_EQ(m->jnt_type[j], types[j]);
    EXPECT_EQ(m->jnt_qposadr[j], j);
    EXPECT_EQ(m->jnt_dofadr[j], j);
    EXPECT_EQ(m->jnt_limited[j], 0);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(m->jnt_axis[3 * j + k], (j == 3 ? 0 : j) == k ? 1.0 : 0.0);
    EXPECT_EQ(m->dof_damping[j], 0);
    EXPECT_EQ(m->dof_armature[j], 0);
    EXPECT_EQ(m->dof_frictionloss[j], 0);
    EXPECT_EQ(m->jnt_stiffness[j], 0);
  }
  // the hinge on the tilt axis through O
  for (int k = 0; k < 3; ++k) EXPECT_EQ(m->jnt_pos[3 * 3 + k], 0);
  ASSERT_EQ(m->nu, 4);
  ASSERT_EQ(m->ntendon, 4);
  for (int i = 0; i < 4; ++i) {
    const std::string link = "link" + std::to_string(i + 1), act = "F" + std::to_string(i + 1);
    const int t = id(m.get(), mjOBJ_TENDON, link.c_str());
    ASSERT_GE(t, 0) << link;
    EXPECT_EQ(id(m.get(), mjOBJ_ACTUATOR, act.c_str()), i);
    EXPECT_EQ(m->actuator_trntype[i], mjTRN_TENDON);
    EXPECT_EQ(m->actuator_trnid[2 * i], t);
    EXPECT_EQ(m->actuator_gear[6 * i], 1);
    EXPECT_EQ(m->actuator_ctrllimited[i], 0);
    EXPECT_EQ(m->actuator_forcelimited[i], 0);
    EXPECT_EQ(m->actuator_dyntype[i], mjDYN_NONE);
    EXPECT_EQ(m->actuator_gaintype[i], mjGAIN_FIXED);
    EXPECT_EQ(m->actuator_gainprm[mjNGAIN * i], 1);
    EXPECT_EQ(m->actuator_biastype[i], mjBIAS_NONE);
    EXPECT_EQ(m->tendon_limited[t], 0);
    EXPECT_EQ(m->tendon_damping[t], 0);
    EXPECT_EQ(m->tendon_stiffness[t], 0);
    EXPECT_EQ(m->tendon_frictionloss[t], 0);
    // the ranges, written for information, are the robot's
    EXPECT_EQ(m->tendon_range[2 * t], r.length(i + 1).min);
    EXPECT_EQ(m->tendon_range[2 * t + 1], r.length(i + 1).max);
  }
  EXPECT_EQ(m->jnt_range[2 * 3], r.phi_range.min);
  EXPECT_EQ(m->jnt_range[2 * 3 + 1], r.phi_range.max);
  // nothing else acts: no equality constraints, no contacts, no medium
  EXPECT_EQ(m->neq, 0);
  for (int g = 0; g < m->ngeom; ++g) EXPECT_EQ(m->geom_contype[g] | m->geom_conaffinity[g], 0);
  EXPECT_TRUE(m->opt.disableflags & mjDSBL_CONTACT);
  EXPECT_EQ(m->opt.gravity[0], 0);
  EXPECT_EQ(m->opt.gravity[1], 0);
  EXPECT_EQ(m->opt.gravity[2], -r.spec.gravity);
  EXPECT_EQ(m->opt.density, 0);
  EXPECT_EQ(m->opt.viscosity, 0);
  // the masses: m + payload at M; the base's body the same moments about the hinge as m_A at A
  const int grip = id(m.get(), mjOBJ_BODY, "gripper"), base = id(m.get(), mjOBJ_BODY, "base");
  ASSERT_GE(grip, 0);
  ASSERT_GE(base, 0);
  EXPECT_EQ(m->body_mass[grip], r.spec.m + 15);
  const double OA = r.spec.OA, mr = m->body_mass[base] * m->body_ipos[3 * base + 2];
  const double I = m->body_mass[base] * m->body_ipos[3 * base + 2] * m->body_ipos[3 * base + 2] + m->body_inertia[3 * base];
  EXPECT_NEAR(mr, r.spec.m_A * OA, 1e-14 * r.spec.m_A * OA);
  EXPECT_NEAR(I, r.spec.m_A * OA * OA, 1e-14 * r.spec.m_A * OA * OA);
  EXPECT_NEAR(m->body_mass[base], r.spec.m_A, 1e-8 * r.spec.m_A);
  // the mass matrix is Mq: diag(m + payload x 3, m_A OA^2)
  DataPtr d(mj_makeData(m.get()));
  d->qpos[0] = 0.1, d->qpos[1] = 1.4, d->qpos[2] = 0.2, d->qpos[3] = 0.3;
  mj_forward(m.get(), d.get());
  mjtNum M[16];
  mj_fullM(m.get(), M, d->qM);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      const double want = i != j ? 0 : i < 3 ? r.spec.m + 15 : r.spec.m_A * OA * OA;
      EXPECT_NEAR(M[4 * i + j], want, 1e-13 * (r.spec.m + 15)) << i << "," << j;
    }
}

TEST(Mjcf, AccelerationsLengthsAndMomentsAreEq3sAtRandomStatesAndForces) {
  const Robot& r = paper_robot();
  const int n = 2000;
  for (const double payload : {0.0, 15.0, 50.0}) {
    const Worst w = random_states(r, payload, n, 24u + static_cast<unsigned>(payload));
    const std::string what = "paper robot, payload " + std::to_string(payload) + " kg";
    print(what.c_str(), w);
    expect_agreement(w, n);
  }
}

TEST(Mjcf, AnotherRobotAndANameToEscapeAgreeToo) {
  const Robot r = other_robot();
  ASSERT_NE(r.spec.OA, paper_robot().spec.OA);
  const Outcome<std::string> xml = mjcf_model(r, 7.25);
  ASSERT_TRUE(xml);
  EXPECT_NE(xml->find("&lt;&quot;tripod&quot;&gt; &amp;"), std::string::npos);
  const int n = 500;
  const Worst w = random_states(r, 7.25, n, 7);
  print("other robot, payload 7.25 kg", w);
  expect_agreement(w, n);
}

TEST(Mjcf, TheComparisonWouldSeeAWrongModel) {
  // the check is not vacuous: the paper robot's model against another robot's dynamics disagrees
  const Robot& r = paper_robot();
  ModelPtr m = load_robot(r, 0);
  ASSERT_TRUE(m);
  DataPtr d(mj_makeData(m.get()));
  Worst w;
  const Pose q{Vec3(0.1, 1.4, 0.2), 0.2};
  compare(r, m.get(), d.get(), q, Vec4::Zero(), Vec4(800, 700, 600, 1500), 1.0, w);  // payload differs
  EXPECT_GT(w.qacc, 1e-4);
  Worst w2;
  RobotSpec s = r.spec;
  s.OA *= 1.001;
  compare(*make_robot(s), m.get(), d.get(), q, Vec4::Zero(), Vec4(800, 700, 600, 1500), 0, w2);  // OA differs
  EXPECT_GT(w2.qacc, 1e-6);
  EXPECT_GT(w2.length, 1e-5);
}

TEST(Mjcf, MuJoCosRk4StepsFollowTheProjectsRk4) {
  // MuJoCo's integrator RK4 and tripod::rk4_step are the same scheme on the same equations: 300 steps of
  // 1 ms with the forces held (those of a small acceleration at the start)
  const Robot& r = paper_robot();
  const double payload = 15;
  ModelPtr m = load_robot(r, payload);
  ASSERT_TRUE(m);
  ASSERT_EQ(m->opt.integrator, mjINT_RK4);
  ASSERT_EQ(m->opt.timestep, 0.001);
  DataPtr d(mj_makeData(m.get()));
  DynState s;
  s.q = Vec4(0.05, 1.45, 0.15, 0.1);
  s.qd = Vec4(0.02, -0.03, 0.01, 0.02);
  const Outcome<Vec4> F = inverse_dynamics(r, Pose{s.q.head<3>(), s.q[3]}, Vec4(0.1, -0.2, 0.3, -0.1), payload);
  ASSERT_TRUE(F);
  for (int i = 0; i < 4; ++i) d->qpos[i] = s.q[i], d->qvel[i] = s.qd[i], d->ctrl[i] = (*F)[i];
  double worst = 0;
  for (int k = 0; k < 300; ++k) {
    mj_step(m.get(), d.get());
    s = rk4_step(r, s, 0.001, *F, payload);
    for (int i = 0; i < 4; ++i) worst = std::max({worst, std::abs(d->qpos[i] - s.q[i]), std::abs(d->qvel[i] - s.qd[i])});
  }
  std::printf("RK4, 300 steps of 1 ms: worst difference of qpos, qvel %.3g\n", worst);
  EXPECT_LE(worst, 1e-11);
  EXPECT_GT(std::abs(s.q[0] - 0.05), 1e-4);  // it moved
}

TEST(Mjcf, ABadPayloadIsRefusedInOneLine) {
  const Robot& r = paper_robot();
  // (and a payload past the physical range every mass is held to, robot.hpp kPhysical)
  for (const double p : {-1.0, -1e-300, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(),
                         -std::numeric_limits<double>::infinity(), 1.000001e6, 1e308}) {
    const Outcome<std::string> xml = mjcf_model(r, p);
    ASSERT_FALSE(xml) << p;
    EXPECT_EQ(xml.error().code, Error::Code::invalid_argument);
    EXPECT_NE(xml.error().message.find("payload"), std::string::npos) << xml.error().message;
    EXPECT_EQ(xml.error().message.find('\n'), std::string::npos) << xml.error().message;
  }
  EXPECT_TRUE(mjcf_model(r, 0));
  EXPECT_TRUE(mjcf_model(r, 1e6));
  EXPECT_TRUE(mjcf_model(r));
}
