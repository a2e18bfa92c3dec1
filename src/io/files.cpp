#include "tripod/io/files.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

namespace tripod::io {

namespace {

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep)) out.push_back(trim(item));
  if (!s.empty() && s.back() == sep) out.push_back("");
  return out;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

}  // namespace

Outcome<std::vector<Reading>> load_readings(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Error{Error::Code::invalid_argument, path + ": cannot read the readings file"};
  const char* names[8] = {"l1", "l2", "l3", "l4", "x", "y", "z", "phi"};
  int col[8];
  bool have_header = false;
  std::vector<Reading> out;
  std::string line;
  int ln = 0;
  size_t ncols = 0;
  while (std::getline(in, line)) {
    ++ln;
    const auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    line = trim(line);
    if (line.empty()) continue;
    const auto f = split(line, ',');
    const std::string at = path + ":" + std::to_string(ln) + ": ";
    if (!have_header) {
      std::map<std::string, int> pos;
      for (size_t i = 0; i < f.size(); ++i) pos[f[i]] = static_cast<int>(i);
      for (int k = 0; k < 8; ++k) {
        if (!pos.count(names[k]))
          return Error{Error::Code::invalid_argument, at + "header lacks column '" + names[k] + "' (expected l1,l2,l3,l4,x,y,z,phi)"};
        col[k] = pos[names[k]];
      }
      ncols = f.size();
      have_header = true;
      continue;
    }
    if (f.size() != ncols)
      return Error{Error::Code::invalid_argument, at + "expected " + std::to_string(ncols) + " fields, got " + std::to_string(f.size())};
    double v[8];
    for (int k = 0; k < 8; ++k) {
      const std::string& s = f[col[k]];
      char* end = nullptr;
      v[k] = std::strtod(s.c_str(), &end);
      if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v[k]))
        return Error{Error::Code::invalid_argument, at + names[k] + ": expected a finite number, got '" + s + "'"};
    }
    out.push_back(Reading{Lengths{v[0], v[1], v[2], v[3]}, Pose{Vec3(v[4], v[5], v[6]), v[7]}});
  }
  if (!have_header) return Error{Error::Code::invalid_argument, path + ": no header line (expected l1,l2,l3,l4,x,y,z,phi)"};
  if (out.empty()) return Error{Error::Code::invalid_argument, path + ": no readings"};
  return out;
}

Outcome<bool> write_mesh(const Mesh& mesh, const std::string& path) {
  const bool ply = ends_with(path, ".ply"), obj = ends_with(path, ".obj");
  if (!ply && !obj) return Error{Error::Code::invalid_argument, path + ": expected a .ply or .obj file name"};
  std::ofstream out(path);
  if (!out) return Error{Error::Code::invalid_argument, path + ": cannot write"};
  char buf[128];
  if (ply) {
    out << "ply\nformat ascii 1.0\ncomment tripod service area boundary, metres\n"
        << "element vertex " << mesh.vertices.size() << "\nproperty double x\nproperty double y\nproperty double z\n"
        << "element face " << mesh.triangles.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    for (const auto& v : mesh.vertices) {
      std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g\n", v.x(), v.y(), v.z());
      out << buf;
    }
    for (const auto& t : mesh.triangles) out << "3 " << t[0] << ' ' << t[1] << ' ' << t[2] << '\n';
  } else {
    out << "# tripod service area boundary, metres\n";
    for (const auto& v : mesh.vertices) {
      std::snprintf(buf, sizeof buf, "v %.9g %.9g %.9g\n", v.x(), v.y(), v.z());
      out << buf;
    }
    for (const auto& t : mesh.triangles) out << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  }
  if (!out) return Error{Error::Code::invalid_argument, path + ": write failed"};
  return true;
}

Outcome<bool> write_section_csv(const Section& s, const std::string& path) {
  std::ofstream out(path);
  if (!out) return Error{Error::Code::invalid_argument, path + ": cannot write"};
  out << "curve,x,y,z\n";
  char buf[128];
  for (size_t c = 0; c < s.curves.size(); ++c)
    for (const auto& p : s.curves[c]) {
      std::snprintf(buf, sizeof buf, "%zu,%.9g,%.9g,%.9g\n", c, p.x(), p.y(), p.z());
      out << buf;
    }
  if (!out) return Error{Error::Code::invalid_argument, path + ": write failed"};
  return true;
}

Outcome<bool> write_trajectory_csv(const Robot& r, const Trajectory& tr, double payload, double dt, const std::string& path) {
  std::ofstream out(path);
  if (!out) return Error{Error::Code::invalid_argument, path + ": cannot write"};
  out << kTrajectoryHeader << "\n";
  const double T = tr.duration();
  const int n = std::max(1, static_cast<int>(std::ceil(T / dt - 1e-9)));
  char buf[512];
  for (int k = 0; k <= n; ++k) {
    const double t = std::min(T, k * dt);
    const MotionState m = tr.at(t);
    Vec4 F = Vec4::Constant(NAN);
    if (m.ok)
      if (auto f = inverse_dynamics(r, m.q, m.qdd, payload)) F = *f;
    std::snprintf(buf, sizeof buf, "%.6f,%.9f,%.9f,%.9f,%.9f,%.9g,%.9g,%.9g,%.9g,%.9f,%.9f,%.9f,%.9f,%.6f,%.6f,%.6f,%.6f\n", t,
                  m.l[0], m.l[1], m.l[2], m.l[3], m.ld[0], m.ld[1], m.ld[2], m.ld[3], m.q.p_OM.x(), m.q.p_OM.y(),
                  m.q.p_OM.z(), m.q.phi, F[0], F[1], F[2], F[3]);
    out << buf;
  }
  if (!out) return Error{Error::Code::invalid_argument, path + ": write failed"};
  return true;
}

}  // namespace tripod::io
