#include "tripod/io/robot_file.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "tripod/workspace.hpp"

using namespace tripod;

namespace {

std::string paper_text() {
  std::ifstream in(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// the paper's file with one line replaced
std::string with_line(const std::string& find, const std::string& replace) {
  std::string t = paper_text();
  const auto at = t.find(find);
  EXPECT_NE(at, std::string::npos) << find;
  const auto end = t.find('\n', at);
  return t.substr(0, at) + replace + t.substr(end);
}

int line_of(const std::string& text, const std::string& find) {
  const auto at = text.find(find);
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<long>(at), '\n'));
}

void expect_error(const std::string& text, const std::string& key, int line, const std::string& what) {
  auto r = io::parse_robot(text, "robot.yaml");
  ASSERT_FALSE(r.ok()) << "accepted a robot it should refuse (" << key << ")";
  const std::string& m = r.error().message;
  EXPECT_NE(m.find("robot.yaml:" + std::to_string(line) + ":"), std::string::npos) << m;
  EXPECT_NE(m.find(key), std::string::npos) << m;
  EXPECT_NE(m.find(what), std::string::npos) << m;
  EXPECT_EQ(m.find('\n'), std::string::npos) << "one line: " << m;
}

}  // namespace

TEST(RobotFile, PaperFileIsThePapersRobot) {
  auto r = io::load_robot(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  ASSERT_TRUE(r.ok()) << r.error().message;
  const RobotSpec a = r->spec, b = paper_spec();
  EXPECT_EQ(a.name, "paper");
  EXPECT_DOUBLE_EQ(a.OB, b.OB);
  EXPECT_DOUBLE_EQ(a.OA, b.OA);
  EXPECT_DOUBLE_EQ(a.OK, b.OK);
  EXPECT_DOUBLE_EQ(a.DK, b.DK);
  for (int i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(a.length[i].min, b.length[i].min);
    EXPECT_DOUBLE_EQ(a.length[i].max, b.length[i].max);
  }
  EXPECT_DOUBLE_EQ(a.force_max, 2300);
  EXPECT_DOUBLE_EQ(a.speed_unloaded, 0.065);
  EXPECT_DOUBLE_EQ(a.speed_full_load, 0.045);
  EXPECT_DOUBLE_EQ(a.m, 50);
  EXPECT_DOUBLE_EQ(a.m_A, 60);
  EXPECT_DOUBLE_EQ(a.m_G, 15);
  const Robot rb = *make_robot(b);
  for (int i = 0; i < kHingeCount; ++i) {
    EXPECT_LT((r->spec.hinge[i].axis - rb.spec.hinge[i].axis).norm(), 1e-9) << i;
    EXPECT_NEAR(r->spec.hinge[i].half_angle, rb.spec.hinge[i].half_angle, 1e-9) << i;
  }
  EXPECT_NEAR(r->phi_range.min, rb.phi_range.min, 1e-9);
  EXPECT_NEAR(r->phi_range.max, rb.phi_range.max, 1e-9);
  // link 4's range spans phi from about -0.81 to +0.44 rad
  EXPECT_NEAR(r->phi_range.min, -0.81, 0.01);
  EXPECT_NEAR(r->phi_range.max, 0.44, 0.01);
}

TEST(RobotFile, ErrorsNameFileLineAndKey) {
  const std::string t = paper_text();
  {
    std::string s = with_line("  OA: 0.7911", "");
    expect_error(s, "geometry.OA", line_of(s, "geometry:"), "missing");
  }
  {
    std::string s = with_line("  OB: 0.3553", "  OB: abc");
    expect_error(s, "geometry.OB", line_of(s, "  OB: abc"), "expected a finite number");
  }
  {
    std::string s = with_line("  OK: 0.5554", "  OK: -0.5");
    expect_error(s, "geometry.OK", line_of(s, "  OK: -0.5"), "expected a length in [0.001, 100] m, got -0.5");
  }
  {
    std::string s = with_line("  l2: {min", "  l2: {min: 1.8, max: 1.750}");
    expect_error(s, "links.l2", line_of(s, "  l2: {min: 1.8"), "min < max");
  }
  {
    std::string s = with_line("  l1: {min", "  l1: {min: 1.160, max: [1]}");
    expect_error(s, "links.l1.max", line_of(s, "  l1: {min: 1.160, max: [1]}"), "expected a number");
  }
  {
    std::string s = with_line("  m_A: 60", "  m_A: 60\n  m_B: 3");
    expect_error(s, "masses.m_B", line_of(s, "  m_B: 3"), "unknown key");
  }
  {
    std::string s = with_line("  l4: {min", "  l4: {min: 3.0, max: 4.0}");
    expect_error(s, "links.l4", line_of(s, "  l4: {min: 3.0"), "impossible geometry");
  }
  {
    std::string s = with_line("  A:  {axis", "  A:  {axis: [0, 1, 0], half_angle: 0}");
    expect_error(s, "hinge_limits.A.half_angle", line_of(s, "  A:  {axis: [0, 1, 0], half_angle: 0}"), "(0, pi]");
  }
  {
    std::string s = with_line("  B:  {axis", "  B:  {axis: [0, 0, 0], half_angle: 1}");
    expect_error(s, "hinge_limits.B.axis", line_of(s, "  B:  {axis: [0, 0, 0]"), "non-zero");
  }
  {
    std::string s = with_line("  C:  {axis", "  C:  {axis: [0, 1], half_angle: 1}");
    expect_error(s, "hinge_limits.C.axis", line_of(s, "  C:  {axis: [0, 1]"), "three numbers");
  }
  {
    std::string s = with_line("  enabled: true", "  enabled: maybe");
    expect_error(s, "hinge_limits.enabled", line_of(s, "  enabled: maybe"), "true or false");
  }
  {
    std::string s = with_line("  DK: 0.100", "  DK: [0.1");
    auto r = io::parse_robot(s, "robot.yaml");
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("not valid YAML"), std::string::npos) << r.error().message;
  }
  {
    // links 1..3 that cannot reach any common point
    std::string s = with_line("  l1: {min", "  l1: {min: 3.0, max: 3.1}");
    auto r = io::parse_robot(s, "robot.yaml");
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.error().message.find("impossible geometry"), std::string::npos) << r.error().message;
  }
  auto missing = io::load_robot("/nonexistent/robot.yaml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().message.find("cannot read"), std::string::npos);
  EXPECT_FALSE(io::parse_robot("", "empty.yaml").ok());
  EXPECT_FALSE(io::parse_robot("- 1\n- 2\n", "list.yaml").ok());
}

// a value no machine of this kind has is refused where it enters, with its physical range (robot.hpp,
// kPhysical), and the value just inside the range is still taken
TEST(RobotFile, ValuesOutsideTheirPhysicalRangeAreRefused) {
  struct Case { const char* find; const char* line; const char* key; const char* what; };
  const Case bad[] = {
      {"  m: 50", "  m: 1e308", "masses.m", "expected a mass in (0, 1e+06] kg, got 1e+308"},
      {"  m: 50", "  m: 1e30", "masses.m", "(0, 1e+06] kg"},
      {"  m_A: 60", "  m_A: 1000001", "masses.m_A", "(0, 1e+06] kg"},
      {"  OB: 0.3553", "  OB: 1e30", "geometry.OB", "expected a length in [0.001, 100] m, got 1e+30"},
      {"  OB: 0.3553", "  OB: 0.0009", "geometry.OB", "[0.001, 100] m"},
      {"  l1: {min", "  l1: {min: 1.160, max: 1e30}", "links.l1.max", "[0.001, 100] m"},
      {"  force_max: 2300", "  force_max: 1e30", "actuator.force_max", "(0, 1e+07] N"},
      {"  speed_unloaded: 0.065", "  speed_unloaded: 11", "actuator.speed_unloaded", "(0, 10] m/s"},
      {"gravity: 9.81", "gravity: 1e30", "gravity", "[0, 100] m/s^2"},
      {"  m_G: 15", "  m_G: 1e7", "masses.m_G", "[0, 1e+06] kg"},
      {"  DK: 0.100", "  DK: 101", "geometry.DK", "[0, 100] m"},
  };
  for (const Case& c : bad) {
    const std::string s = with_line(c.find, c.line);
    expect_error(s, c.key, line_of(s, c.line), c.what);
  }
  // the ranges' own ends are machines too (a heavy one, a fast one)
  EXPECT_TRUE(io::parse_robot(with_line("  m: 50", "  m: 1000000"), "heavy.yaml").ok());
  EXPECT_TRUE(io::parse_robot(with_line("  m_A: 60", "  m_A: 1000000"), "heavy.yaml").ok());
  EXPECT_TRUE(io::parse_robot(with_line("gravity: 9.81", "gravity: 100"), "g.yaml").ok());
}

TEST(RobotFile, HingeLimitsCanBeSwitchedOffAndDefault) {
  auto off = io::parse_robot(with_line("  enabled: true", "  enabled: false"), "off.yaml");
  ASSERT_TRUE(off.ok()) << off.error().message;
  EXPECT_FALSE(off->spec.hinge_limits);
  auto on = io::parse_robot(paper_text(), "on.yaml");
  // on the working branch (the machine's own) the hinges cost a little; the lengths alone allow the
  // mirror branch the same volume again, behind the base, where the machine cannot go
  const double v_off = volume(*off).volume, v_on = volume(*on).volume;
  EXPECT_GT(v_off, v_on);
  Robot mirrored = *off;
  mirrored.spec.assembly = Branch::mirror;
  EXPECT_NEAR(volume(mirrored).volume, v_off, 1e-9 * v_off);
  // a file without the section takes the documented defaults
  std::string t = paper_text();
  t = t.substr(0, t.find("hinge_limits:"));
  auto def = io::parse_robot(t, "default.yaml");
  ASSERT_TRUE(def.ok()) << def.error().message;
  EXPECT_TRUE(def->spec.hinge_limits);
  EXPECT_NEAR(volume(*def).volume, volume(*on).volume, 1e-9);
  // one hinge off
  auto one = io::parse_robot(with_line("  B:  {axis", "  B:  {enabled: false, axis: [0, 1, 0], half_angle: 1.0}"), "one.yaml");
  ASSERT_TRUE(one.ok()) << one.error().message;
  EXPECT_FALSE(one->hinge_active(HingeId::B));
  EXPECT_GT(volume(*one).volume, volume(*on).volume);
}
