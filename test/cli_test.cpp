// The command-line contract: JSON shapes, exit codes, one-line errors.
#include <gtest/gtest.h>

#include <cstring>
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "host/telemetry.hpp"
#include "sim/closed_loop.hpp"
#include "tripod/io/files.hpp"
#include "tripod/io/robot_file.hpp"
#include "tripod/workspace.hpp"

using nlohmann::json;

namespace {

struct RunResult {
  int code;
  std::string out, err;
};

std::string slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::string& tmpdir() {
  static const std::string d = [] {
    char tmpl[] = "/tmp/tripod_cli_XXXXXX";
    return std::string(mkdtemp(tmpl));
  }();
  return d;
}

RunResult run(const std::string& args) {
  const std::string o = tmpdir() + "/stdout", e = tmpdir() + "/stderr";
  const std::string cmd = std::string(TRIPOD_BIN) + " " + args + " >" + o + " 2>" + e + " </dev/null";
  const int st = std::system(cmd.c_str());
  return RunResult{WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(o), slurp(e)};
}

RunResult run_prefixed(const std::string& prefix, const std::string& args) {
  const std::string o = tmpdir() + "/stdout", e = tmpdir() + "/stderr";
  const std::string cmd = prefix + std::string(TRIPOD_BIN) + " " + args + " >" + o + " 2>" + e + " </dev/null";
  const int st = std::system(cmd.c_str());
  return RunResult{WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(o), slurp(e)};
}

json run_json(const std::string& args) {
  const RunResult r = run(args + " --json");
  EXPECT_EQ(r.code, 0) << args << "\n" << r.err;
  try {
    return json::parse(r.out);  // exactly one JSON object: parse() rejects trailing content
  } catch (const std::exception& ex) {
    ADD_FAILURE() << args << ": not one JSON object: " << ex.what() << "\n" << r.out;
    return json();
  }
}

void expect_bad(const std::string& args, const std::string& fragment = "") {
  const RunResult r = run(args);
  EXPECT_NE(r.code, 0) << args;
  EXPECT_LT(r.code, 128) << args << ": crashed";
  EXPECT_TRUE(r.out.empty()) << args << ": printed on stdout: " << r.out;
  ASSERT_FALSE(r.err.empty()) << args;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": not one line: " << r.err;
  EXPECT_EQ(r.err.rfind("tripod: error: ", 0), 0u) << r.err;
  if (!fragment.empty()) {
    EXPECT_NE(r.err.find(fragment), std::string::npos) << args << ": " << r.err;
  }
}

}  // namespace

TEST(Cli, InverseKinematics) {
  const json j = run_json("ik --x -0.297 --y 1.117 --z 0.759 --phi 0.323");
  ASSERT_EQ(j["l"].size(), 4u);
  const double l0[4] = {1.400, 1.500, 1.352, 0.903};
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(j["l"][i].get<double>(), l0[i], 1e-3);
  EXPECT_TRUE(j["within_limits"].get<bool>());
  EXPECT_TRUE(j["violations"].empty());
  // outside the ranges is an answer, not an error
  const json k = run_json("ik --x 0 --y 2.5 --z 0 --phi 0");
  EXPECT_FALSE(k["within_limits"].get<bool>());
  EXPECT_GE(k["violations"].size(), 2u);
  EXPECT_EQ(k["violations"][0]["kind"], "too_long");
}

TEST(Cli, ForwardKinematics) {
  const json j = run_json("fk --l 1.4,1.5,1.352,0.903");
  EXPECT_NEAR(j["x"].get<double>(), -0.297, 1e-3);
  EXPECT_NEAR(j["y"].get<double>(), 1.117, 1e-3);
  EXPECT_NEAR(j["z"].get<double>(), 0.759, 1e-3);
  EXPECT_NEAR(j["phi"].get<double>(), 0.323, 1e-3);
  const json m = run_json("fk --l 1.4,1.5,1.352,0.903 --branch mirror");
  EXPECT_EQ(m["branch"], "mirror");
  EXPECT_NEAR(m["x"].get<double>(), j["x"].get<double>(), 1e-12);
  EXPECT_GT(std::abs(m["y"].get<double>() - j["y"].get<double>()), 0.1);
  expect_bad("fk --l 1.4,1.5,1.352,3.0", "cannot");
}

TEST(Cli, Position) {
  const json j = run_json("position --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2");
  EXPECT_TRUE(j["reachable"].get<bool>());
  EXPECT_EQ(j["l"].size(), 4u);
  EXPECT_EQ(j["reason"], "");
  const json k = run_json("position --from 1.4,1.5,1.352,0.903 --to 0.3,1.5,-0.7");
  EXPECT_FALSE(k["reachable"].get<bool>());
  EXPECT_NE(k["reason"].get<std::string>().find("link 3 too long"), std::string::npos);
  EXPECT_EQ(k["nearest"].size(), 3u);
  EXPECT_TRUE(k["phi"].is_number());
  expect_bad("position --from 1.4,1.5,1.352 --to 0.3,1.5,-0.7", "expected 4");
  expect_bad("position --from 1.4,1.5,1.352,0.903 --to 0.3,x,-0.7", "expected a number");
}

TEST(Cli, Workspace) {
  const auto robot = *tripod::io::load_robot(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  const json j = run_json("workspace");
  EXPECT_NEAR(j["volume_m3"].get<double>(), tripod::volume(robot).volume, 1e-9);
  EXPECT_EQ(j["bounds"]["min"].size(), 3u);
  EXPECT_LT(j["bounds"]["min"][1].get<double>(), j["bounds"]["max"][1].get<double>());
  const json c = run_json("workspace --contains 0.3,1.5,-0.7");
  EXPECT_FALSE(c["inside"].get<bool>());
  EXPECT_EQ(c["reasons"][0]["link"], 3);
  const json in = run_json("workspace --phi 0.323 --contains -0.297,1.117,0.7595");
  EXPECT_TRUE(in["inside"].get<bool>());
  EXPECT_LT(in["volume_m3"].get<double>(), j["volume_m3"].get<double>());
  const json nh = run_json("--no-hinge-limits workspace");
  EXPECT_GT(nh["volume_m3"].get<double>(), j["volume_m3"].get<double>());
  // files
  const std::string csv = tmpdir() + "/sec.csv", ply = tmpdir() + "/mesh.ply", obj = tmpdir() + "/mesh.obj";
  const json s = run_json("workspace --section z=0.2 --out " + csv + " --mesh " + ply + " --mesh-n 24");
  EXPECT_GT(s["section"]["points"].get<int>(), 10);
  EXPECT_EQ(slurp(csv).rfind("curve,x,y,z\n", 0), 0u);
  EXPECT_EQ(slurp(ply).rfind("ply\n", 0), 0u);
  EXPECT_GT(s["mesh"]["triangles"].get<int>(), 100);
  run_json("workspace --mesh " + obj + " --mesh-n 16");
  EXPECT_EQ(slurp(obj).rfind("# tripod", 0), 0u);
  expect_bad("workspace --section w=1 --out " + csv, "--section");
  expect_bad("workspace --section z=0", "--out");
  expect_bad("workspace --mesh " + tmpdir() + "/mesh.txt", ".ply or .obj");
  expect_bad("workspace --contains 1,2", "expected 3");
  expect_bad("workspace --phi nan", "finite");
}

TEST(Cli, Identify) {
  const std::string one = tmpdir() + "/one.csv", many = tmpdir() + "/many.csv", bad = tmpdir() + "/bad.csv";
  std::ofstream(one) << "l1,l2,l3,l4,x,y,z,phi\n1.400,1.500,1.352,0.903,-0.297,1.117,0.759,0.323\n";
  const json j = run_json("identify --readings " + one);
  EXPECT_NEAR(j["OB"].get<double>(), 0.3553, 5e-5);
  EXPECT_NEAR(j["OA"].get<double>(), 0.7911, 5e-5);
  // several exact readings of the paper's robot: the fit returns its geometry
  const auto robot = *tripod::io::load_robot(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  {
    std::ofstream f(many);
    f << "# synthetic\nphi,x,y,z,l1,l2,l3,l4\n";
    const double pts[][4] = {{-0.3, 1.1, 0.7, 0.3}, {0.2, 1.3, 0.1, -0.2}, {0.1, 1.2, -0.4, -0.6}, {-0.2, 1.0, 0.9, 0.4}};
    for (const auto& p : pts) {
      const tripod::Pose q{tripod::Vec3(p[0], p[1], p[2]), p[3]};
      const auto l = tripod::inverse_kinematics(robot, q);
      char buf[256];
      std::snprintf(buf, sizeof buf, "%.12f,%.12f,%.12f,%.12f,%.12f,%.12f,%.12f,%.12f\n", p[3], p[0], p[1], p[2], l[0], l[1], l[2], l[3]);
      f << buf;
    }
  }
  const json k = run_json("identify --readings " + many);
  EXPECT_EQ(k["readings"], 4);
  EXPECT_NEAR(k["OK"].get<double>(), 0.5554, 1e-8);
  EXPECT_NEAR(k["DK"].get<double>(), 0.100, 1e-8);
  EXPECT_LT(k["max_abs"].get<double>(), 1e-9);
  // --out: the robot file with the identified geometry, which loads
  const std::string out = tmpdir() + "/identified-geometry.yaml";
  const json w = run_json("identify --readings " + many + " --out " + out);
  EXPECT_EQ(w["robot_file"], out);
  const auto back = tripod::io::load_robot(out);
  ASSERT_TRUE(back.ok()) << back.error().message;
  EXPECT_NEAR(back->spec.OK, 0.5554, 1e-8);
  EXPECT_NEAR(back->spec.DK, 0.100, 1e-8);
  expect_bad("identify --readings " + one + " --out " + out, "several readings");
  std::ofstream(bad) << "l1,l2,l3,l4,x,y,z,phi\n1.4,1.5,oops,0.9,0,1,0,0\n";
  expect_bad("identify --readings " + bad, ":2:");
  expect_bad("identify --readings /nonexistent.csv", "cannot read");
}

// Every CSV the tool writes follows io/csv.hpp's one precision policy: each field is exactly what the
// policy writes for the number it reads as, in its column's quantity (a time written %.4f, say, fails).
// The demo's folder (trajectories, Fig. 9, sections) and simulate's three files; a CSV of a header this
// test does not know fails too, so that a new table is added here.
TEST(Cli, EveryCsvTheToolWritesFollowsThePrecisionPolicy) {
  namespace fs = std::filesystem;
  const std::string d = tmpdir() + "/policy";
  fs::create_directories(d);
  ASSERT_EQ(run("demo --out " + d).code, 0);
  ASSERT_EQ(run("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --csv " + d + "/m.csv --compare " + d + "/c.csv --telemetry " + d +
                "/tm.csv").code, 0);
  const std::vector<tripod::Columns> known = {
      tripod::trajectory_columns(), sim::compare_columns(), host::telemetry_columns(),
      {{"curve", tripod::Quantity::count}, {"x", tripod::Quantity::length}, {"y", tripod::Quantity::length}, {"z", tripod::Quantity::length}}};
  int files = 0;
  for (const auto& e : fs::directory_iterator(d)) {
    if (e.path().extension() != ".csv") continue;
    std::ifstream in(e.path());
    std::string header, line;
    std::getline(in, header);
    const tripod::Columns* cols = nullptr;
    for (const auto& k : known)
      if (tripod::io::csv_header(k) == header) cols = &k;
    ASSERT_NE(cols, nullptr) << e.path() << ": a table this test does not know: " << header;
    size_t rows = 0, bad = 0;
    std::string first_bad;
    while (std::getline(in, line)) {
      ++rows;
      std::stringstream ss(line);
      std::string f;
      for (size_t j = 0; std::getline(ss, f, ','); ++j) {
        ASSERT_LT(j, cols->size()) << e.path() << ": " << line;
        if (tripod::io::format_cell(std::strtod(f.c_str(), nullptr), (*cols)[j].quantity) != f && ++bad == 1)
          first_bad = (*cols)[j].name + " '" + f + "' in: " + line;
      }
    }
    EXPECT_GT(rows, 0u) << e.path();
    EXPECT_EQ(bad, 0u) << e.path() << ": " << first_bad;
    ++files;
  }
  EXPECT_EQ(files, 13);  // the demo's 7 trajectories, its Fig. 9 table and 2 sections; simulate's 3
}

// tripod calibrate --points: exact synthetic points of a map 2 mm and 1.5 % off the nominal one give that
// map back (to the file's printed precision), a robot file that loads with it, and bad input one line
TEST(Cli, CalibratePoints) {
  const std::string pts = tmpdir() + "/points.csv", out = tmpdir() + "/calibrated.yaml", bad = tmpdir() + "/badpts.csv";
  const auto robot = *tripod::io::load_robot(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  double t_off[4], t_gain[4];
  {
    std::ofstream f(pts);
    f << "tape_l1,tape_l2,tape_l3,tape_l4,reported_l1,reported_l2,reported_l3,reported_l4\n";
    for (int i = 0; i < 4; ++i) t_off[i] = robot.spec.sensor[i].offset - 0.002, t_gain[i] = robot.spec.sensor[i].gain * 1.015;
    for (int k = 0; k < 5; ++k) {
      double tape[4], rep[4];
      for (int i = 0; i < 4; ++i) {
        const double c = 300 + 800 * k + 17 * i;  // counts over the stroke
        tape[i] = t_off[i] + t_gain[i] * c;
        rep[i] = robot.spec.sensor[i].offset + robot.spec.sensor[i].gain * c;
      }
      char b[256];
      std::snprintf(b, sizeof b, "%.12f,%.12f,%.12f,%.12f,%.12f,%.12f,%.12f,%.12f\n", tape[0], tape[1], tape[2], tape[3], rep[0], rep[1], rep[2], rep[3]);
      f << b;
    }
  }
  const json j = run_json("calibrate --points " + pts + " --out " + out);
  ASSERT_EQ(j["sensors"].size(), 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(j["sensors"][i]["offset"].get<double>(), t_off[i], 1e-9) << i;
    EXPECT_NEAR(j["sensors"][i]["gain"].get<double>(), t_gain[i], 1e-12) << i;
    EXPECT_LT(j["sensors"][i]["residual_max"].get<double>(), 1e-9);
    EXPECT_GT(j["sensors"][i]["correction_max"].get<double>(), 1.5e-3);  // the old map was off by 2 mm and more
  }
  const auto back = tripod::io::load_robot(out);
  ASSERT_TRUE(back.ok()) << back.error().message;
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(back->spec.sensor[i].gain, t_gain[i], 1e-12);
  EXPECT_EQ(back->spec.OB, robot.spec.OB);
  // the robot file itself only with --in-place; bad points: one line, nothing written
  expect_bad("calibrate --points " + pts + " --out " + std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml", "--in-place");
  std::ofstream(bad) << "reported_l1,reported_l2,reported_l3,reported_l4,tape_l1,tape_l2,tape_l3,tape_l4\n1.4,1.5,1.3,0.9,1.4,x,1.3,0.9\n";
  expect_bad("calibrate --points " + bad + " --out " + tmpdir() + "/never.yaml", ":2:");
  EXPECT_FALSE(std::ifstream(tmpdir() + "/never.yaml").good());
  std::ofstream(bad) << "reported_l1,reported_l2,reported_l3,reported_l4,tape_l1,tape_l2,tape_l3,tape_l4\n1.4,1.5,1.3,0.9,1.4,1.5,1.3,0.9\n";
  expect_bad("calibrate --points " + bad, "three points");
}

TEST(Cli, Robot) {
  const json j = run_json("robot");
  EXPECT_EQ(j["name"], "paper");
  EXPECT_NEAR(j["derived"]["phi_range"][0].get<double>(), -0.81, 0.01);
  EXPECT_NEAR(j["derived"]["phi_range"][1].get<double>(), 0.44, 0.01);
  EXPECT_TRUE(j["hinge_limits"]["enabled"].get<bool>());
  const json nh = run_json("robot --no-hinge-limits");
  EXPECT_FALSE(nh["hinge_limits"]["enabled"].get<bool>());
}

TEST(Cli, BadInput) {
  expect_bad("ik --x abc --y 1 --z 0 --phi 0", "--x");
  expect_bad("ik --x nan --y 1 --z 0 --phi 0", "finite");
  expect_bad("ik --x inf --y 1 --z 0 --phi 0", "finite");
  expect_bad("ik --x 1e308 --y 1 --z 0 --phi 0", "at most 1000");
  expect_bad("position --from 1.4,1.5,1.352,0.903 --to 1e308,0,0", "at most 1000");
  expect_bad("ik --x 1 --y 1 --z 0", "phi");
  expect_bad("ik --x 1 --y 1 --z 0 --phi 0 --bogus");
  expect_bad("fk --l 1.4,1.5,1.352", "expected 4");
  expect_bad("fk --l 1.4,1.5,,1.352", "expected a number");
  expect_bad("fk --l 1.4,1.5,1.352,0.903 --branch left");
  expect_bad("frobnicate");
  expect_bad("");
  expect_bad("--config /nonexistent.yaml robot", "cannot read");
  const std::string broken = tmpdir() + "/broken.yaml";
  std::ofstream(broken) << "name: x\ngeometry: {OB: 0.3, OA: 0.8, OK: 0.5}\n";
  expect_bad("--config " + broken + " robot", "geometry.DK");
}

TEST(Cli, Plan) {
  const std::string csv = tmpdir() + "/plan.csv";
  const json j = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law line-cubic --T 30 --payload 15 --csv " + csv);
  for (const char* k : {"feasible", "violations", "T", "rod_travel", "sign_changes", "peak_speed", "peak_force", "final"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_TRUE(j["feasible"].get<bool>());
  EXPECT_EQ(j["verdict"], "feasible");
  ASSERT_TRUE(j["reasons"].is_array());
  EXPECT_FALSE(j["reasons"].empty());
  EXPECT_EQ(j["reasons"][0], j["certificate"]["message"]);
  EXPECT_DOUBLE_EQ(j["T"].get<double>(), 30.0);
  EXPECT_EQ(j["rod_travel"].size(), 4u);
  EXPECT_EQ(j["final"]["l"].size(), 4u);
  EXPECT_TRUE(j["mu"].is_number());
  const std::string text = slurp(csv);
  EXPECT_EQ(text.rfind("t,l1,l2,l3,l4,dl1,dl2,dl3,dl4,x,y,z,phi,F1,F2,F3,F4\n", 0), 0u);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 3002);  // header + 3001 samples at 0.01 s
  // auto duration: the least feasible
  const json a = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law link-sine");
  EXPECT_TRUE(a["T_auto"].get<bool>());
  EXPECT_NEAR(a["T"].get<double>(), a["least_T"].get<double>(), 1e-12);
  const json f = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law fastest");
  EXPECT_TRUE(f["feasible"].get<bool>());
  EXPECT_LT(f["T"].get<double>(), a["T"].get<double>());
  // eq. 17's factor
  const json e = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law line-soft --phi-law eq17 --mu 6 --T 40");
  EXPECT_NEAR(e["end"]["phi"].get<double>(), 12 * 0.3230109 / 18, 1e-6);
  // the paper's target at the paper's T: answered, infeasible, with reasons
  const json p = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.3,1.5,-0.7 --law line-cubic --T 7.1 --payload 15");
  EXPECT_FALSE(p["feasible"].get<bool>());
  EXPECT_EQ(p["verdict"], "infeasible");
  EXPECT_FALSE(p["target_reachable"].get<bool>());
  EXPECT_FALSE(p["violations"].empty());
  EXPECT_EQ(p["reasons"][0], p["violations"][0]["message"]);
  // --hold-forces where every reachable tilt overloads link 4 at rest: flagged, not hidden
  const json h = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.2889,1.4745,-0.6881 --payload 15 --hold-forces --T 50");
  EXPECT_TRUE(h["force_limited"].get<bool>());
  EXPECT_FALSE(h["feasible"].get<bool>());
  // no duration works: answered (exit 0), not refused, with T null and the reason; the figures and
  // violations are of a slow move along the same path, which the JSON names
  const json ff = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law fastest --payload 500");
  EXPECT_FALSE(ff["feasible"].get<bool>());
  EXPECT_TRUE(ff["T"].is_null());
  EXPECT_NE(ff["reason"].get<std::string>().find("static forces"), std::string::npos) << ff["reason"];
  EXPECT_EQ(ff["analysed_law"], "link-sine");
  ASSERT_FALSE(ff["violations"].empty());
  EXPECT_EQ(ff["violations"][0]["kind"], "force");
  const std::string none_csv = tmpdir() + "/none.csv";
  const RunResult na = run("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --payload 500 --json --csv " + none_csv);
  EXPECT_EQ(na.code, 0) << na.err;
  const json an = json::parse(na.out);
  EXPECT_TRUE(an["T"].is_null());
  EXPECT_TRUE(an["least_T"].is_null());
  EXPECT_FALSE(an["feasible"].get<bool>());
  EXPECT_EQ(an["verdict"], "no_duration");
  ASSERT_FALSE(an["reasons"].empty());
  EXPECT_EQ(an["reasons"][0], an["reason"]);
  EXPECT_EQ(an["reasons"][0], an["least_T_note"]);
  EXPECT_NE(an["reason"].get<std::string>().find("no duration"), std::string::npos) << an["reason"];
  EXPECT_DOUBLE_EQ(an["analysed_T"].get<double>(), 100.0);
  EXPECT_FALSE(an.contains("csv"));
  EXPECT_FALSE(std::filesystem::exists(none_csv));  // no trajectory: none written, and stderr says so
  EXPECT_NE(na.err.find("no trajectory written"), std::string::npos) << na.err;
  // the text's first line ends on the verdict's word
  const RunResult tx = run("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T 4");
  EXPECT_EQ(tx.code, 0) << tx.err;
  EXPECT_EQ(tx.out.rfind("link-sine: T = 4.000 s, infeasible\n", 0), 0u) << tx.out;
  const RunResult tn = run("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --payload 500");
  EXPECT_EQ(tn.out.rfind("link-sine: no_duration, no duration", 0), 0u) << tn.out;
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law fastest --T 5", "--T");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law link-sine --phi-law eq17", "--phi-law");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law fastest --payload 500", "no duration");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --payload 500", "no duration");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law wobble");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T -3", "--T");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T soon", "--T");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --mu 3", "--phi-law eq17");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --dt 0", "--dt");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --dt 1e-9 --T 5", "--dt");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T 1e300", "--T");
  expect_bad("plan --from 1.4,1.5,1.352,9 --to 0.1,1.4,0.2", "cannot");
}

TEST(Cli, Dynamics) {
  const json j = run_json("dynamics --q -0.297,1.117,0.7595,0.323 --qdd 0,0,0,0 --payload 15");
  ASSERT_EQ(j["F"].size(), 4u);
  const json back = run_json("dynamics --q -0.297,1.117,0.7595,0.323 --payload 15 --F " +
                             std::to_string(j["F"][0].get<double>()) + "," + std::to_string(j["F"][1].get<double>()) + "," +
                             std::to_string(j["F"][2].get<double>()) + "," + std::to_string(j["F"][3].get<double>()));
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(back["qdd"][i].get<double>(), 0.0, 1e-4);
  // without --payload the gripper carries none: less force in the gripper links
  const json none = run_json("dynamics --q -0.297,1.117,0.7595,0.323 --qdd 0,0,0,0");
  EXPECT_NE(none["F"][1].get<double>(), j["F"][1].get<double>());
  expect_bad("dynamics --q -0.297,1.117,0.7595,0.323", "exactly one");
  expect_bad("dynamics --q -0.297,1.117,0.7595 --qdd 0,0,0,0", "expected 4");
  expect_bad("dynamics --q -0.297,1.117,0.7595,0.323 --qdd 0,0,0,0 --payload -1", "--payload");
}

TEST(Cli, Simulate) {
  const std::string cmp = tmpdir() + "/cmp.csv", csv = tmpdir() + "/sim.csv";
  const json j = run_json("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --payload 15 --fault sensor-open:2@2.5 --compare " +
                          cmp + " --csv " + csv);
  for (const char* k : {"contour_error_max", "contour_error_rms", "final_error", "link_error_max", "faults", "commands_outside_limits"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["commands_outside_limits"], 0);
  ASSERT_EQ(j["faults"].size(), 1u);
  EXPECT_LE(j["faults"][0]["time_to_safe_state"].get<double>(), 0.0011);
  EXPECT_EQ(slurp(csv).rfind("t,l1,l2,l3,l4,dl1,dl2,dl3,dl4,x,y,z,phi,F1,F2,F3,F4\n", 0), 0u);
  EXPECT_EQ(slurp(cmp).rfind("t,program_l1,", 0), 0u);
  // the same seed, the same answer
  const json a = run_json("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --seed 5");
  const json b = run_json("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --seed 5");
  EXPECT_EQ(a["contour_error_max"], b["contour_error_max"]);
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --fault melt:2@1", "--fault");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --fault sensor-open:7@1", "--fault");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --fault lost-commands:2@1", "--fault");
  // (no EPOS in simulate: a fault of it would do nothing, silently)
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --fault turntable@1", "EPOS");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --fault epos-line@1", "EPOS");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --slow 9:100", "--slow");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --seed -1", "--seed");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T 9000", "3600 s");
}

TEST(Cli, Demo) {
  const std::string out = tmpdir() + "/demo";
  const RunResult r = run("demo --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("initial reading"), std::string::npos);
  EXPECT_NE(r.out.find("NOT reachable"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(out + "/service_area.ply"));
  EXPECT_TRUE(std::filesystem::exists(out + "/section_z0.csv"));
  EXPECT_NE(r.out.find("disagree with its own limits"), std::string::npos);
  EXPECT_NE(r.out.find("nearest feasible case"), std::string::npos);
  EXPECT_NE(r.out.find("Closed loop"), std::string::npos);
  EXPECT_EQ(slurp(out + "/fig9_line-cubic.csv").rfind("t,program_l1,", 0), 0u);
  for (const char* law : {"link-sine", "line-cubic", "line-soft", "fastest"}) {
    const std::string text = slurp(out + "/" + law + ".csv");
    EXPECT_EQ(text.rfind("t,l1,l2,l3,l4,dl1,dl2,dl3,dl4,x,y,z,phi,F1,F2,F3,F4\n", 0), 0u) << law;
  }
}

namespace {

// the data a report page carries (the JSON of its #tripod-data script)
json report_data(const std::string& file) {
  const std::string html = slurp(file);
  const std::string open = "<script id=\"tripod-data\" type=\"application/json\">";
  const auto a = html.find(open);
  if (a == std::string::npos) return json();
  const auto b = html.find("</script>", a);
  return json::parse(html.substr(a + open.size(), b - a - open.size()));
}

size_t csv_rows(const std::string& file) {
  const std::string t = slurp(file);
  return static_cast<size_t>(std::count(t.begin(), t.end(), '\n')) - 1;
}

}  // namespace

TEST(Cli, DemoReport) {
  const std::string out = tmpdir() + "/demo_report";
  const RunResult r = run("demo --out " + out);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("report -> " + out + "/report.html"), std::string::npos);
  const json run_file = json::parse(slurp(out + "/run.json"));
  ASSERT_EQ(run_file["plans"].size(), 7u);  // the nearest feasible case's four laws, the three as written
  EXPECT_TRUE(std::filesystem::exists(out + "/robot.yaml"));
  EXPECT_NE(slurp(out + "/summary.txt").find("nearest feasible case"), std::string::npos);
  const json d = report_data(out + "/report.html");
  ASSERT_TRUE(d.is_object());
  ASSERT_EQ(d["laws"].size(), 7u);
  EXPECT_EQ(d["laws"][0]["name"], "link-sine");
  EXPECT_EQ(d["laws"][4]["name"], "as-written_link-sine");
  EXPECT_EQ(d["plans"][4]["law"], "as-written_link-sine");
  EXPECT_EQ(d["plans"][4]["feasible"], false);  // the paper's case breaks its limits
  EXPECT_NEAR(d["laws"][4]["t"].back().get<double>(), 7.1, 1e-9);
  EXPECT_EQ(d["laws"][1]["t"].size(), csv_rows(out + "/line-cubic.csv"));
  EXPECT_EQ(d["closed_loop"]["t"].size(), csv_rows(out + "/fig9_line-cubic.csv"));
  EXPECT_EQ(d["sections"].size(), 2u);
  EXPECT_GT(d["mesh"]["f"].size(), 1000u);
  EXPECT_EQ(d["plans"].size(), 7u);
  EXPECT_NEAR(d["robot"]["geometry"]["OA"].get<double>(), 0.7911, 1e-9);
  // self-contained: no script or style is loaded from anywhere
  const std::string html = slurp(out + "/report.html");
  EXPECT_EQ(html.find("<script src"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
}

TEST(Cli, ReportFromAFolder) {
  const std::string dir = tmpdir() + "/rep";
  std::filesystem::create_directories(dir);
  const json p = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law line-soft --T 14 --payload 15 --csv " + dir +
                          "/move.csv");
  ASSERT_TRUE(p.contains("csv"));
  std::ofstream(dir + "/notes.csv") << "a,b\n1,2\n";  // not a trajectory: left alone and named
  const json j = run_json("report --from " + dir);
  EXPECT_EQ(j["report"], dir + "/report.html");
  EXPECT_EQ(j["laws"], json::array({"move"}));
  EXPECT_TRUE(j["closed_loop"].is_null());
  const std::string notes = j["notes"].dump();
  EXPECT_NE(notes.find("notes.csv"), std::string::npos) << notes;
  EXPECT_NE(notes.find("computed from the robot file"), std::string::npos) << notes;
  const json d = report_data(dir + "/report.html");
  ASSERT_EQ(d["laws"].size(), 1u);
  EXPECT_EQ(d["laws"][0]["t"].size(), csv_rows(dir + "/move.csv"));
  EXPECT_NEAR(d["laws"][0]["t"].back().get<double>(), 14.0, 1e-9);
  EXPECT_NEAR(d["laws"][0]["p"][0].back().get<double>(), 0.1, 1e-6);  // ends at the target
  EXPECT_EQ(d["sections"].size(), 2u);
  // --out elsewhere
  const json j2 = run_json("report --from " + dir + " --out " + tmpdir() + "/elsewhere.html");
  EXPECT_TRUE(std::filesystem::exists(tmpdir() + "/elsewhere.html"));

  // plan --report writes the same kind of page in one step
  const json pr = run_json("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law link-sine --report " + tmpdir() + "/plan.html");
  EXPECT_EQ(pr["report"], tmpdir() + "/plan.html");
  const json dp = report_data(tmpdir() + "/plan.html");
  ASSERT_EQ(dp["laws"].size(), 1u);
  EXPECT_EQ(dp["plans"][0]["law"], "link-sine");
  EXPECT_EQ(dp["plans"][0]["feasible"], pr["feasible"]);
}

TEST(Cli, InputsAreRegularFilesOfBoundedSize) {
  // each refused before it is read, with one line: nothing blocks (a FIFO with no writer), runs without
  // end (a device) or swallows memory. The commands run under timeout 20: a hang fails, not waits.
  const std::string d = tmpdir() + "/inputs";
  std::filesystem::create_directories(d);
  ASSERT_EQ(mkfifo((d + "/fifo").c_str(), 0600), 0);
  {
    std::ofstream big(d + "/big.yaml");
    big << slurp(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml") << "# " << std::string(size_t(1) << 20, 'x') << "\n";
  }
  const std::string t = "timeout 20 ";
  auto bad = [&](const std::string& args, const std::string& fragment) {
    const RunResult r = run_prefixed(t, args);
    EXPECT_NE(r.code, 0) << args;
    EXPECT_NE(r.code, 124) << args << ": hung";
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << args << ": " << r.err;
  };
  bad("--config " + d + "/fifo robot", "a FIFO");
  bad("--config /dev/zero robot", "a device");
  bad("--config " + d + " robot", "a directory");
  bad("--config " + d + "/big.yaml robot", "read limit");
  bad("identify --readings " + d + "/fifo", "a FIFO");
  bad("identify --readings /dev/zero", "a device");
  // the paper's file as it is still loads
  EXPECT_EQ(run("--config " + std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml robot").code, 0);
  // report: a run.json nested 100 000 deep (the recursive parse would exhaust the stack)
  const std::string rep = d + "/rep";
  std::filesystem::create_directories(rep);
  ASSERT_EQ(run("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T 14 --csv " + rep + "/move.csv").code, 0);
  std::ofstream(rep + "/run.json") << "{\"plans\": " << std::string(100000, '[') << std::string(100000, ']') << "}";
  bad("report --from " + rep, "nested deeper than 64");
  std::ofstream(rep + "/run.json") << "{\"title\": \"[[[[ not nesting ]]]]\", \"plans\": [[[1]]]}";
  EXPECT_EQ(run("report --from " + rep).code, 0);  // brackets in strings do not count
  std::filesystem::remove(rep + "/run.json");
  // a device where a file of the folder would be: named, not read
  std::filesystem::create_symlink("/dev/zero", rep + "/summary.txt");
  const RunResult dv = run_prefixed(t, "report --from " + rep + " --json");
  ASSERT_EQ(dv.code, 0) << dv.err;
  EXPECT_NE(dv.out.find("summary.txt (not a regular file: not read)"), std::string::npos) << dv.out;
}

TEST(Cli, NoNonFiniteAnswers) {
  // an input that makes a result non-finite is refused with the reason, never answered with null or inf
  const std::string q = "--q -0.297,1.117,0.7595,0.323";
  expect_bad("dynamics " + q + " --qdd 1e308,0,0,0", "not finite");
  expect_bad("dynamics " + q + " --qdd 0,0,0,0 --payload 1e308", "--payload: expected a mass in [0, 1e6] kg");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --payload 1e308", "--payload: expected a mass in [0, 1e6] kg");
  expect_bad("dynamics " + q + " --qdd 1e305,0,0,0 --payload 1e6", "not finite");
  // a singular pose (M at hinge B: link 2 has no direction), refused alike by --qdd and --F
  expect_bad("dynamics --q 0.3553,0,0,0 --qdd 0,0,0,0", "singular");
  expect_bad("dynamics --q 0.3553,0,0,0 --F 1,1,1,1", "singular");
  const json ok = run_json("dynamics " + q + " --F 100,200,300,400");
  for (const auto& a : ok["qdd"]) EXPECT_TRUE(a.is_number());
  // identify: a reading far outside any machine
  const std::string rd = tmpdir() + "/huge_reading.csv";
  std::ofstream(rd) << "l1,l2,l3,l4,x,y,z,phi\n1e308,1.5,1.352,0.903,-0.297,1.117,0.7595,0.323\n";
  expect_bad("identify --readings " + rd, "within 1e3 m");
  // a robot file in the wrong units by 1e300: refused, not answered with a tilt range of NaN
  std::string yaml = slurp(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  for (const char* key : {"OB: ", "OA: ", "OK: ", "DK: "}) {
    const auto at = yaml.find(key) + std::strlen(key);
    const auto end = yaml.find_first_of(" \n", at);
    yaml.replace(at, end - at, yaml.substr(at, end - at) + "e-300");
  }
  for (const char* key : {"min: ", "max: "})
    for (size_t at = yaml.find(key); at != std::string::npos; at = yaml.find(key, at + 1)) {
      const size_t v = at + std::strlen(key), end = yaml.find_first_of(",}", v);
      yaml.replace(v, end - v, yaml.substr(v, end - v) + "e-300");
    }
  std::ofstream(tmpdir() + "/tiny.yaml") << yaml;
  expect_bad("--config " + tmpdir() + "/tiny.yaml robot", "geometry.OB: expected a length in");
}

TEST(Cli, WritesAreCheckedToTheEnd) {
  // a full disk is an error; a failed write leaves the old file whole and no temporary file behind; a
  // device or a pipe is written in place; a FIFO nobody reads is an error, not a wait
  const std::string d = tmpdir() + "/writes";
  std::filesystem::create_directories(d);
  const std::string mv = "--from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2";
  expect_bad("simulate " + mv + " --csv /dev/full", "No space left on device");
  expect_bad("simulate " + mv + " --compare /dev/full", "No space left on device");
  expect_bad("simulate " + mv + " --telemetry /dev/full", "No space left on device");
  expect_bad("plan " + mv + " --csv /dev/full", "No space left on device");
  expect_bad("workspace --section z=0 --out /dev/full", "No space left on device");
  std::ofstream(d + "/old.csv") << "old\n";
  // at most one 1 KiB block may be written (SIGXFSZ ignored, so that the write fails with EFBIG)
  const RunResult big = run_prefixed("bash -c 'trap \"\" XFSZ; ulimit -f 1; exec \"$0\" \"$@\"' ", "plan " + mv + " --csv " + d + "/old.csv");
  EXPECT_NE(big.code, 0);
  EXPECT_NE(big.err.find("cannot write"), std::string::npos) << big.err;
  EXPECT_EQ(slurp(d + "/old.csv"), "old\n");
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(d)) files += e.path().filename().string().rfind("old.csv", 0) == 0;
  EXPECT_EQ(files, 1);  // no old.csv.XXXXXX left
  // a write that cannot be made durable (fsync fails) is an error too, and changes nothing
  const RunResult unsynced = run_prefixed("LD_PRELOAD=" TRIPOD_FAIL_FSYNC " ", "plan " + mv + " --csv " + d + "/old.csv");
  EXPECT_NE(unsynced.code, 0);
  EXPECT_NE(unsynced.err.find("cannot write (Input/output error)"), std::string::npos) << unsynced.err;
  EXPECT_EQ(slurp(d + "/old.csv"), "old\n");
  files = 0;
  for (const auto& e : std::filesystem::directory_iterator(d)) files += e.path().filename().string().rfind("old.csv", 0) == 0;
  EXPECT_EQ(files, 1);
  // a replaced file keeps its mode
  std::filesystem::permissions(d + "/old.csv", std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  EXPECT_EQ(run("plan " + mv + " --csv " + d + "/old.csv").code, 0);
  EXPECT_EQ(std::filesystem::status(d + "/old.csv").permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  std::ofstream(d + "/old.csv") << "old\n";
  // through a pipe, and through a link to a file (the link stays a link)
  const RunResult piped = run_prefixed("{ ", "plan " + mv + " --csv /dev/stdout | cat; }");
  EXPECT_EQ(piped.code, 0) << piped.err;
  EXPECT_EQ(piped.out.rfind(std::string(tripod::io::kTrajectoryHeader) + "\n", 0), 0u) << piped.out.substr(0, 200);
  std::filesystem::create_symlink(d + "/old.csv", d + "/link.csv");
  EXPECT_EQ(run("plan " + mv + " --csv " + d + "/link.csv").code, 0);
  EXPECT_TRUE(std::filesystem::is_symlink(d + "/link.csv"));
  EXPECT_EQ(slurp(d + "/old.csv").rfind(std::string(tripod::io::kTrajectoryHeader) + "\n", 0), 0u);
  ASSERT_EQ(mkfifo((d + "/fifo").c_str(), 0600), 0);
  const RunResult fifo = run_prefixed("timeout 20 ", "plan " + mv + " --csv " + d + "/fifo");
  EXPECT_NE(fifo.code, 0);
  EXPECT_NE(fifo.code, 124) << "hung";
  EXPECT_NE(fifo.err.find("nobody reads"), std::string::npos) << fifo.err;
}

TEST(Cli, MessagesAreOneLineOfTheToolsOwn) {
  const std::string paper = slurp(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  // a key given twice: YAML forbids it, and the first value would have won
  std::string dup = paper;
  dup.replace(dup.find("  OA: 0.7911"), 12, "  OA: 0.7911\n  OA: 0.8");
  std::ofstream(tmpdir() + "/dup.yaml") << dup;
  expect_bad("--config " + tmpdir() + "/dup.yaml robot", "geometry.OA: given twice (first on line");
  // a block scalar where a number belongs: its line breaks do not break the message's line
  std::string block = paper;
  block.replace(block.find("  OB: 0.3553"), 12, "  OB: |\n    0.3553\n    1");
  std::ofstream(tmpdir() + "/block.yaml") << block;
  expect_bad("--config " + tmpdir() + "/block.yaml robot", "geometry.OB: expected a finite number");
  // a name that is not UTF-8: the JSON still comes out, with U+FFFD for the bad bytes
  std::string latin = paper;
  latin.replace(latin.find("name: "), 6, "name: caf\xe9 ");
  std::ofstream(tmpdir() + "/latin.yaml") << latin;
  const json lj = run_json("--config " + tmpdir() + "/latin.yaml robot");
  EXPECT_NE(lj.dump().find("caf\xef\xbf\xbd"), std::string::npos) << lj.dump().substr(0, 200);
  // control bytes from a file are shown escaped, not sent to the terminal
  std::ofstream(tmpdir() + "/ctl.csv") << "l1,l2,l3,l4,x,y,z,phi\n1.4,1.5,1.352,0.903,-0.297,1.117,0.7595,\x1b[31mred\n";
  const RunResult r = run("identify --readings " + tmpdir() + "/ctl.csv");
  EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("\\x1b[31mred"), std::string::npos) << r.err;
}

TEST(Cli, EmptyOptionValuesAreRefused) {
  // each would otherwise read as "not given" and answer something else than was asked
  expect_bad("workspace --phi ''", "--phi: an empty value");
  expect_bad("workspace --contains ''", "--contains: an empty value");
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --payload ''", "--payload: an empty value");
  expect_bad("simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --yaw ''", "--yaw: an empty value");
  expect_bad("--config '' robot", "--config: an empty value");
  // flags take no value and are not affected
  EXPECT_EQ(run("--no-hinge-limits robot").code, 0);
}

// every flag a command does not use with the chosen law (or mode) is refused, not ignored: the audit
// of every command's options, one case per rule
TEST(Cli, FlagsACommandDoesNotUseAreRefused) {
  const std::string mv = "--from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2";
  const std::string key = tmpdir() + "/flags.key";
  ASSERT_EQ(run("keygen --out " + key).code, 0);
  for (const std::string cmd : {"plan", "simulate"}) {
    expect_bad(cmd + " " + mv + " --law fastest --T 5", "the fastest law finds its own duration");
    expect_bad(cmd + " " + mv + " --hold-fraction 0.5", "--hold-fraction needs --hold-forces");
  }
  expect_bad("plan " + mv + " --law link-sine --phi-law eq17", "only the line laws");
  expect_bad("plan " + mv + " --law fastest --phi-law positioning", "only the line laws");
  expect_bad("plan " + mv + " --law line-cubic --mu 2", "--mu needs --phi-law eq17");
  const std::string to = " --dcu udp://127.0.0.1:9 --key " + key + " --to 0.1,1.4,0.2";
  expect_bad("run" + to + " --law fastest --T 5", "the fastest law finds its own duration");
  expect_bad("run" + to + " --hold-fraction 0.5", "--hold-fraction needs --hold-forces");
  expect_bad("run" + to + " --law link-sine --phi-law eq17", "only the line laws");
  expect_bad("run" + to + " --mu 2", "--mu needs --phi-law eq17");
  expect_bad("pil --to 0.1,1.4,0.2 --key " + key, "go with --pty");
  expect_bad("pil --to 0.1,1.4,0.2 --law fastest --T 4", "the fastest law finds its own duration");
  expect_bad("pil --pty " + tmpdir() + "/flags.pty --key " + key + " --law fastest", "go with a move");
  expect_bad("dcu-sim --key " + key + " --listen udp://127.0.0.1:0 --pty " + tmpdir() + "/flags.pty2", "exactly one of");
  expect_bad("dynamics --q 0.1,1.4,0.2,0.3 --qdd 0,0,0,0 --F 1,1,1,1", "--qdd excludes --F");
  expect_bad("workspace --out " + tmpdir() + "/flags.csv", "--out needs --section");
  expect_bad("workspace --section z=0.2", "--section needs --out");
  expect_bad("workspace --mesh-n 20", "--mesh-n needs --mesh");
  expect_bad("--json demo --out " + tmpdir() + "/flags_demo", "demo: --json");
  expect_bad("--no-hinge-limits keygen --out " + tmpdir() + "/flags2.key", "a key does not depend on the robot");
  expect_bad("--config " + std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml key-record --key " + key + " --out " +
                 tmpdir() + "/flags.rec",
             "a key does not depend on the robot");
  // nothing was written by the refused commands
  EXPECT_FALSE(std::filesystem::exists(tmpdir() + "/flags2.key"));
  EXPECT_FALSE(std::filesystem::exists(tmpdir() + "/flags.rec"));
  EXPECT_FALSE(std::filesystem::exists(tmpdir() + "/flags_demo"));
}

TEST(Cli, ReportBadInput) {
  const std::string dir = tmpdir() + "/rep_bad";
  std::filesystem::create_directories(dir);
  expect_bad("report --from " + tmpdir() + "/no_such_folder", "not a folder");
  expect_bad("report --from " + dir, "nothing to plot");
  expect_bad("report", "--from");
  // a good folder and its page, then damage: the old page stays whole, no temporary file is left
  ASSERT_EQ(run("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T 14 --csv " + dir + "/move.csv").code, 0);
  ASSERT_EQ(run("report --from " + dir).code, 0);
  const std::string page = slurp(dir + "/report.html");
  {
    std::string csv = slurp(dir + "/move.csv");
    const auto second = csv.find('\n', csv.find('\n') + 1);
    csv.insert(second + 1, "0.02,1.4,oops,1.35,0.9,0,0,0,0,0,1,0,0.3,0,0,0,0\n");
    std::ofstream(dir + "/move.csv") << csv;
  }
  expect_bad("report --from " + dir, "move.csv:3: l2: expected a number");
  EXPECT_EQ(slurp(dir + "/report.html"), page);
  for (const auto& e : std::filesystem::directory_iterator(dir))  // no temporary page left behind
    EXPECT_FALSE(e.path().filename().string().rfind("report.html.", 0) == 0) << e.path();
  ASSERT_EQ(run("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T 14 --csv " + dir + "/move.csv").code, 0);
  std::ofstream(dir + "/short.csv") << "t,l1,l2,l3,l4,dl1,dl2,dl3,dl4,x,y,z,phi,F1,F2,F3,F4\n0,1,2\n";
  expect_bad("report --from " + dir, "short.csv:2: expected 17 fields, got 3");
  std::filesystem::remove(dir + "/short.csv");
  std::ofstream(dir + "/back.csv") << "t,l1,l2,l3,l4,dl1,dl2,dl3,dl4,x,y,z,phi,F1,F2,F3,F4\n"
                                   << "0,1,1,1,1,0,0,0,0,0,1,0,0,0,0,0,0\n0,1,1,1,1,0,0,0,0,0,1,0,0,0,0,0,0\n";
  expect_bad("report --from " + dir, "back.csv:3: t: expected times that increase");
  std::filesystem::remove(dir + "/back.csv");
  std::ofstream(dir + "/section_z0.csv") << "curve,x,y,z\n0,0.1,1.0,0\n0,nan,1.1,0\n";
  expect_bad("report --from " + dir, "section_z0.csv:3: x: expected a finite number");
  std::ofstream(dir + "/section_z0.csv") << "curve,x,y,z\n0,0.1,1.0,0\n-1,0.2,1.1,0\n";
  expect_bad("report --from " + dir, "section_z0.csv:3: curve: expected a curve number");
  std::filesystem::remove(dir + "/section_z0.csv");
  std::ofstream(dir + "/service_area.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nelement face 1\nend_header\n0 0 0\n1 0 0\n";
  expect_bad("report --from " + dir, "service_area.ply:8: expected a vertex");
  std::ofstream(dir + "/service_area.ply") << "ply\nformat ascii 1.0\nelement vertex 3\nelement face 1e3\nend_header\n";
  expect_bad("report --from " + dir, "element face: expected a whole count 0 .. 50000000, got '1e3'");
  std::filesystem::remove(dir + "/service_area.ply");
  std::ofstream(dir + "/run.json") << "{\"title\": ";
  expect_bad("report --from " + dir, "run.json: not valid JSON (at byte 11)");
  std::filesystem::remove(dir + "/run.json");
  expect_bad("report --from " + dir + " --out " + tmpdir() + "/no_such_folder/r.html", "cannot write");
  // without the built web bundle the page cannot be made, and says why
  setenv("TRIPOD_REPORT_ASSETS", (tmpdir() + "/no_assets").c_str(), 1);
  expect_bad("report --from " + dir, "is missing: build the project");
  // ... and a command asked for a page as well as a CSV writes neither
  expect_bad("plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --csv " + dir + "/none.csv --report " + dir + "/none.html",
             "is missing: build the project");
  EXPECT_FALSE(std::filesystem::exists(dir + "/none.csv"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/none.html"));
  unsetenv("TRIPOD_REPORT_ASSETS");
  ASSERT_EQ(run("report --from " + dir).code, 0);
}

// eq. 17's factor: phi(T) = 12 phi0 / (12 + mu) must be a tilt the base can take. Just above -12 the
// end tilt was 2.18e15 rad, answered as a plan; now refused with the range of mu from this start
TEST(Cli, Eq17MuOutsideTheTiltsRange) {
  const std::string mv = "plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --law line-cubic --phi-law eq17 --T 10";
  expect_bad(mv + " --mu -11.9999999999999982", "outside the tilts link 4 allows");
  expect_bad(mv + " --mu -11.9999999999999982 --json", "mu must be at least -3.2");
  expect_bad(mv + " --mu -11", "outside the tilts link 4 allows");
  expect_bad(mv + " --mu -12", "mu must be finite and > -12");
  expect_bad(mv + " --mu -1e300", "mu");
  // within the range: answered, its end tilt eq. 17's
  const json j = run_json(mv + " --mu 1e6");
  EXPECT_NEAR(j["end"]["phi"].get<double>(), 12 * 0.3230109 / (12 + 1e6), 1e-9);
  const json k = run_json(mv + " --mu -2");
  EXPECT_NEAR(k["end"]["phi"].get<double>(), 12 * 0.3230109 / 10, 1e-6);
  EXPECT_LT(std::abs(k["final"]["phi"].get<double>()), 1.0);
}

// a blank in --fault, before a word or after it, is refused alike (strtod skipped a leading one)
TEST(Cli, FaultWithABlank) {
  const std::string mv = "simulate --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T 5 --fault ";
  for (const char* f : {"' stall:1@1'", "'stall:1@ 1'", "'stall:1@1 '", "'stall: 1@1'", "'stall:1 @1'"})
    expect_bad(mv + f, "--fault: expected KIND:LINK@T");
  const std::string key = tmpdir() + "/fault_blank.key";
  ASSERT_EQ(run("keygen --out " + key).code, 0);
  expect_bad("dcu-sim --key " + key + " --listen udp://127.0.0.1:0 --exit-after 1 --fault 'stall:1@ 1'", "--fault: expected KIND:LINK@T");
  expect_bad("dcu-sim --key " + key + " --listen udp://127.0.0.1:0 --exit-after 1 --fault ' stall:1@1'", "--fault: expected KIND:LINK@T");
}

// with --json, help and the version are one JSON object on stdout too
TEST(Cli, JsonHelp) {
  for (const char* args : {"--json --help", "--help --json", "plan --help --json", "--json --help-all", "--json --version"}) {
    const RunResult r = run(args);
    EXPECT_EQ(r.code, 0) << args << "\n" << r.err;
    json j;
    ASSERT_NO_THROW(j = json::parse(r.out)) << args << ": not one JSON object:\n" << r.out;
    ASSERT_TRUE(j.is_object()) << args;
    const std::string key = std::string(args).find("version") != std::string::npos ? "version" : "help";
    ASSERT_TRUE(j[key].is_string()) << args << ": " << r.out;
    EXPECT_NE(j[key].get<std::string>().find("tripod"), std::string::npos) << args;
  }
  EXPECT_NE(json::parse(run("plan --help --json").out)["help"].get<std::string>().find("--phi-law"), std::string::npos);
  // without --json, the text as before
  const RunResult t = run("--help");
  EXPECT_EQ(t.code, 0);
  EXPECT_EQ(t.out.rfind("tripod: plan, simulate and control", 0), 0u) << t.out;
}

namespace {

// the tool at `exe` (not TRIPOD_BIN), as run() runs it
RunResult run_tool_at(const std::string& exe, const std::string& args) {
  const std::string o = tmpdir() + "/stdout", e = tmpdir() + "/stderr";
  const std::string cmd = exe + " " + args + " >" + o + " 2>" + e + " </dev/null";
  const int st = std::system(cmd.c_str());
  return RunResult{WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(o), slurp(e)};
}

}  // namespace

// the default robot file is found at run time: share/tripod/config/paper.yaml beside the tool's bin/
// (an installed prefix), else, for the tool in its build tree, the source tree's; a copy with neither
// says so in one line
TEST(Cli, DefaultRobotFileFoundAtRunTime) {
  namespace fs = std::filesystem;
  const fs::path prefix = fs::path(tmpdir()) / "prefix";
  fs::create_directories(prefix / "bin");
  fs::copy_file(TRIPOD_BIN, prefix / "bin" / "tripod", fs::copy_options::overwrite_existing);
  const std::string exe = (prefix / "bin" / "tripod").string();
  // neither place: a clear error, and --help says no default was found
  const RunResult none = run_tool_at(exe, "robot");
  EXPECT_EQ(none.code, 1);
  EXPECT_TRUE(none.out.empty());
  EXPECT_EQ(none.err.rfind("tripod: error: no robot file: give --config FILE", 0), 0u) << none.err;
  EXPECT_EQ(std::count(none.err.begin(), none.err.end(), '\n'), 1) << none.err;
  EXPECT_NE(none.err.find((prefix / "share/tripod/config/paper.yaml").string()), std::string::npos) << none.err;
  EXPECT_NE(run_tool_at(exe, "--help").out.find("no default found"), std::string::npos);
  // with --config it needs none
  EXPECT_EQ(run_tool_at(exe, "--config " + std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml robot").code, 0);
  // the installed layout (cmake/install.cmake): share/tripod/config/paper.yaml and the report's bundle
  fs::create_directories(prefix / "share" / "tripod" / "config");
  std::string yaml = slurp(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  const size_t at = yaml.find("name: paper\n");
  ASSERT_NE(at, std::string::npos);
  yaml.replace(at, 12, "name: installed\n");
  std::ofstream(prefix / "share" / "tripod" / "config" / "paper.yaml") << yaml;
  const fs::path bundle = fs::path(TRIPOD_BIN).parent_path().parent_path() / "share" / "tripod" / "report";
  fs::copy(bundle, prefix / "share" / "tripod" / "report", fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  const RunResult r = run_tool_at(exe, "robot --json");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(json::parse(r.out)["name"], "installed");
  EXPECT_NE(run_tool_at(exe, "--help").out.find((prefix / "share/tripod/config/paper.yaml").string()), std::string::npos);
  const std::string page = tmpdir() + "/installed.html";
  const RunResult p = run_tool_at(exe, "plan --from 1.4,1.5,1.352,0.903 --to 0.1,1.4,0.2 --T 30 --report " + page);
  EXPECT_EQ(p.code, 0) << p.err;
  EXPECT_TRUE(fs::exists(page));
  // the tool in its build tree: the source tree's robot file, shown by --help
  EXPECT_NE(run("--help").out.find(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml"), std::string::npos);
  EXPECT_EQ(run_json("robot")["name"], "paper");
}

// tripod export --mjcf FILE: the mechanism as a MuJoCo model, written whole; a path that cannot be
// written is one line
TEST(Cli, ExportMjcf) {
  const std::string file = tmpdir() + "/tripod.xml";
  std::filesystem::remove(file);
  const json j = run_json("export --mjcf " + file);
  EXPECT_EQ(j["mjcf"], file);
  const std::string xml = slurp(file);
  EXPECT_EQ(xml.rfind("<mujoco", 0), 0u) << xml.substr(0, 200);
  EXPECT_EQ(j["bytes"].get<size_t>(), xml.size());
  // the payload: the robot file's m_G by default, or --payload
  auto spec = tripod::io::load_robot(std::string(TRIPOD_SOURCE_DIR) + "/config/paper.yaml");
  ASSERT_TRUE(spec.ok());
  EXPECT_DOUBLE_EQ(j["payload"].get<double>(), spec->spec.m_G);
  const RunResult t = run("export --mjcf " + file + " --payload 3.5");
  EXPECT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("payload 3.5 kg"), std::string::npos) << t.out;
  EXPECT_EQ(slurp(file).rfind("<mujoco", 0), 0u);
  expect_bad("export --mjcf " + tmpdir() + "/no_such_folder/tripod.xml", "export: ");
  expect_bad("export --mjcf " + file + " --payload -1", "--payload");
  expect_bad("export", "--mjcf");
  expect_bad("export --mjcf /dev/full", "No space left on device");
}

// the PIL's image: a missing one says where it was looked for and how to make it; a device is refused
// before it is read (the reader takes a file whole)
TEST(Cli, PilWithoutItsFirmware) {
  expect_bad("pil --to 0.1,1.4,0.2 --firmware " + tmpdir() + "/none.elf", "pil: no firmware image at");
  expect_bad("pil --to 0.1,1.4,0.2 --firmware /dev/zero", "not a firmware image");
  expect_bad("pil --to 0.1,1.4,0.2 --firmware " + tmpdir(), "not a firmware image");
}
