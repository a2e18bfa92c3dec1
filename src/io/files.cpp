#include "tripod/io/files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace tripod::io {

namespace {

// read_input's work; with `line`, only until the first newline (at most kMaxLineBytes of it)
constexpr size_t kMaxLineBytes = 1 << 20;
Outcome<std::string> read_checked(const std::string& path, size_t max_bytes, bool line) {
  auto fail = [&](const std::string& why) { return Error{Error::Code::invalid_argument, path + ": " + why}; };
  // O_NONBLOCK: a FIFO's open returns at once (and is refused below instead of waiting for a writer)
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return fail(std::string("cannot read (") + std::strerror(errno) + ")");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const bool dir = S_ISDIR(st.st_mode), fifo = S_ISFIFO(st.st_mode), dev = S_ISCHR(st.st_mode) || S_ISBLK(st.st_mode);
    ::close(fd);
    return fail(std::string("not a regular file (") + (dir ? "a directory" : fifo ? "a FIFO" : dev ? "a device" : "a socket or other") + ")");
  }
  if (size_t(st.st_size) > max_bytes) {
    ::close(fd);
    return fail("larger than the " + std::to_string(max_bytes >> 20) + " MiB read limit");
  }
  std::string out;
  out.resize(line ? std::min(size_t(st.st_size), size_t(65536)) : size_t(st.st_size));
  size_t n = 0;
  for (;;) {
    if (line && (out.find('\n', 0) < n || n >= kMaxLineBytes)) break;
    if (n == out.size()) {
      if (out.size() > max_bytes) break;
      out.resize(std::min(out.size() + 65536, max_bytes + 1));  // (a file that grows as it is read)
      if (n == out.size()) break;
    }
    const ssize_t k = ::read(fd, out.data() + n, out.size() - n);
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) {
      const int e = errno;
      ::close(fd);
      return fail(std::string("cannot read (") + std::strerror(e) + ")");
    }
    if (k == 0) break;
    n += size_t(k);
  }
  ::close(fd);
  if (n > max_bytes) return fail("larger than the " + std::to_string(max_bytes >> 20) + " MiB read limit");
  out.resize(n);
  return out;
}

}  // namespace

Outcome<std::string> read_input(const std::string& path, size_t max_bytes) { return read_checked(path, max_bytes, false); }

namespace {
bool write_all_fd(int fd, const char* p, size_t n) {
  while (n > 0) {
    const ssize_t k = ::write(fd, p, n);
    if (k < 0 && errno == EINTR) continue;
    if (k <= 0) return false;
    p += k, n -= size_t(k);
  }
  return true;
}
}  // namespace

Outcome<bool> write_output(const std::string& path_in, const std::string& content) {
  const std::string& path = path_in;
  auto fail = [&](int e) { return Error{Error::Code::invalid_argument, path + ": cannot write (" + std::strerror(e) + ")"}; };
  // a link is written through, never replaced: the temporary file goes beside what it points to
  std::string target = path;
  struct stat lst {};
  if (::lstat(path.c_str(), &lst) == 0 && S_ISLNK(lst.st_mode))
    if (char* rp = ::realpath(path.c_str(), nullptr)) target = rp, std::free(rp);
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
    return Error{Error::Code::invalid_argument, path + ": cannot write (a directory)"};
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    // a device or a FIFO: written in place (O_NONBLOCK: a FIFO nobody reads fails at once)
    const int fd = ::open(path.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0 && errno == ENXIO && S_ISFIFO(st.st_mode))
      return Error{Error::Code::invalid_argument, path + ": cannot write (a FIFO nobody reads)"};
    if (fd < 0) return fail(errno);
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
    const bool ok = write_all_fd(fd, content.data(), content.size());
    const int e = errno;
    if (::close(fd) != 0 || !ok) return fail(ok ? errno : e);
    return true;
  }
  std::string tmp = target + ".XXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) return fail(errno);
  // the mode of the file it replaces, or what a new file would get
  const mode_t mask = ::umask(0);
  ::umask(mask);
  struct stat old {};
  ::fchmod(fd, ::stat(target.c_str(), &old) == 0 && S_ISREG(old.st_mode) ? (old.st_mode & 07777) : (0666 & ~mask));
  bool ok = write_all_fd(fd, content.data(), content.size());
  int e = errno;
  if (ok && ::fsync(fd) != 0) ok = false, e = errno;
  if (::close(fd) != 0 && ok) ok = false, e = errno;
  if (ok && ::rename(tmp.c_str(), target.c_str()) != 0) ok = false, e = errno;
  if (!ok) {
    ::unlink(tmp.c_str());
    return fail(e);
  }
  return true;
}

int json_depth(const std::string& t) {
  int depth = 0, worst = 0;
  bool in_string = false;
  for (size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    if (in_string) {
      if (c == '\\') ++i;
      else if (c == '"') in_string = false;
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      worst = std::max(worst, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return worst;
}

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
  auto text = read_input(path, kMaxReadingsBytes);
  if (!text) return Error{Error::Code::invalid_argument, text.error().message + " (the readings file)"};
  return parse_readings(*text, path);
}

Outcome<std::vector<Reading>> parse_readings(const std::string& text, const std::string& path) {
  std::istringstream in(text);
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
      // the command line's ranges: lengths and positions within 1e3 m, the tilt within 1e2 rad
      if (std::abs(v[k]) > (k == 7 ? 1e2 : 1e3))
        return Error{Error::Code::invalid_argument, at + names[k] + ": expected a value within " + (k == 7 ? "1e2 rad" : "1e3 m") + ", got '" + s + "'"};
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
  std::ostringstream out;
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
  return write_output(path, out.str());
}

Outcome<bool> write_section_csv(const Section& s, const std::string& path) {
  using Q = Quantity;
  const Columns columns = {{"curve", Q::count}, {"x", Q::length}, {"y", Q::length}, {"z", Q::length}};
  std::vector<double> cells;
  for (size_t c = 0; c < s.curves.size(); ++c)
    for (const auto& p : s.curves[c]) cells.insert(cells.end(), {double(c), p.x(), p.y(), p.z()});
  auto text = csv_text(columns, cells);
  if (!text) return text.error();
  return write_output(path, *text);
}

int Table::index(const std::string& name) const {
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

Outcome<std::string> first_line(const std::string& path) {
  // the same checks as read_input; only the first line is read
  auto text = read_checked(path, kMaxTableBytes, true);
  if (!text) return text.error();
  std::string line = text->substr(0, text->find('\n'));
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return line;
}

Outcome<Table> read_table_csv(const std::string& path) {
  auto text = read_input(path, kMaxTableBytes);
  if (!text) return text.error();
  return parse_table_csv(*text, path);
}

Outcome<Table> parse_table_csv(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  Table t;
  std::string line;
  int ln = 0;
  bool have_header = false;
  while (std::getline(in, line)) {
    ++ln;
    if (const auto h = line.find('#'); h != std::string::npos) line.resize(h);
    line = trim(line);
    if (line.empty()) continue;
    const auto f = split(line, ',');
    const std::string at = path + ":" + std::to_string(ln) + ": ";
    if (!have_header) {
      if (f.size() > size_t(kMaxColumns))
        return Error{Error::Code::invalid_argument, at + "header: " + std::to_string(f.size()) + " columns, more than the " +
                                                        std::to_string(kMaxColumns) + " read"};
      std::set<std::string> seen;  // (linear in the header's width, not its square)
      for (size_t i = 0; i < f.size(); ++i) {
        if (f[i].empty()) return Error{Error::Code::invalid_argument, at + "header: column " + std::to_string(i + 1) + " has no name"};
        if (!seen.insert(f[i]).second) return Error{Error::Code::invalid_argument, at + "header: column '" + f[i] + "' appears twice"};
      }
      t.names = f;
      t.cols.assign(f.size(), {});
      have_header = true;
      continue;
    }
    if (f.size() != t.names.size())
      return Error{Error::Code::invalid_argument,
                   at + "expected " + std::to_string(t.names.size()) + " fields, got " + std::to_string(f.size())};
    for (size_t i = 0; i < f.size(); ++i) {
      char* end = nullptr;
      const double v = std::strtod(f[i].c_str(), &end);
      if (f[i].empty() || end != f[i].c_str() + f[i].size() || std::isinf(v))
        return Error{Error::Code::invalid_argument, at + t.names[i] + ": expected a number, got '" + f[i] + "'"};
      t.cols[i].push_back(v);
    }
    t.lines.push_back(ln);
  }
  if (!have_header) return Error{Error::Code::invalid_argument, path + ": empty (expected a header line)"};
  if (t.rows() == 0) return Error{Error::Code::invalid_argument, path + ": a header but no rows"};
  return t;
}

Table trajectory_table(const Robot& r, const Trajectory& tr, double payload, double dt) {
  Table t;
  for (const auto& c : trajectory_columns()) t.names.push_back(c.name);
  t.cols.assign(t.names.size(), {});
  const double T = tr.duration();
  const int n = std::max(1, static_cast<int>(std::ceil(T / dt - 1e-9)));
  for (auto& c : t.cols) c.reserve(n + 1);
  for (int k = 0; k <= n; ++k) {
    const double time = std::min(T, k * dt);
    const MotionState m = tr.at(time);
    Vec4 F = Vec4::Constant(NAN);
    if (m.ok)
      if (auto f = inverse_dynamics(r, m.q, m.qdd, payload)) F = *f;
    const double row[17] = {time,         m.l[0],       m.l[1],       m.l[2], m.l[3], m.ld[0], m.ld[1], m.ld[2], m.ld[3],
                            m.q.p_OM.x(), m.q.p_OM.y(), m.q.p_OM.z(), m.q.phi, F[0],  F[1],    F[2],    F[3]};
    for (int j = 0; j < 17; ++j) t.cols[j].push_back(row[j]);
  }
  return t;
}

Outcome<bool> write_trajectory_csv(const Robot& r, const Trajectory& tr, double payload, double dt, const std::string& path) {
  const Table t = trajectory_table(r, tr, payload, dt);
  std::vector<double> cells;
  cells.reserve(t.rows() * t.cols.size());
  for (size_t k = 0; k < t.rows(); ++k)
    for (const auto& c : t.cols) cells.push_back(c[k]);
  auto text = csv_text(trajectory_columns(), cells);
  if (!text) return text.error();
  return write_output(path, *text);
}

Outcome<Mesh> read_mesh_ply(const std::string& path) {
  auto text = read_input(path, kMaxTableBytes);
  if (!text) return text.error();
  return parse_mesh_ply(*text, path);
}

Outcome<Mesh> parse_mesh_ply(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  auto bad = [&](int ln, const std::string& what) {
    return Error{Error::Code::invalid_argument, path + ":" + std::to_string(ln) + ": " + what};
  };
  std::string line;
  int ln = 0;
  long nv = -1, nf = -1;
  if (!std::getline(in, line) || trim(line) != "ply") return bad(1, "not a PLY file (expected 'ply')");
  ++ln;
  bool ascii = false, ended = false;
  while (std::getline(in, line)) {
    ++ln;
    std::istringstream ls(line);
    std::string w;
    ls >> w;
    if (w == "format") {
      std::string f;
      ls >> f;
      ascii = f == "ascii";
    } else if (w == "element") {
      std::string what, count, rest;
      ls >> what >> count;
      // the count a whole number, written as one (1e3 or 12abc are not)
      long n = -1;
      if (!count.empty() && count.size() <= 9 && count.find_first_not_of("0123456789") == std::string::npos) n = std::stol(count);
      if (ls >> rest) n = -1;
      if (n < 0 || n > 50'000'000) return bad(ln, "element " + what + ": expected a whole count 0 .. 50000000, got '" + count + "'");
      (what == "vertex" ? nv : what == "face" ? nf : n) = n;
    } else if (w == "end_header") {
      ended = true;
      break;
    }
  }
  if (!ended) return bad(ln, "no end_header");
  if (!ascii) return bad(ln, "only ASCII PLY is read");
  if (nv < 0 || nf < 0) return bad(ln, "header lacks the vertex or face element");
  Mesh m;
  // no more room up front than a large mesh needs: a header may promise more than the file holds
  m.vertices.reserve(std::min(nv, 1L << 20));
  m.triangles.reserve(std::min(nf, 1L << 21));
  for (long i = 0; i < nv; ++i) {
    ++ln;
    double x, y, z;
    if (!std::getline(in, line) || !(std::istringstream(line) >> x >> y >> z) || !std::isfinite(x + y + z))
      return bad(ln, "expected a vertex 'x y z'");
    m.vertices.emplace_back(x, y, z);
  }
  for (long i = 0; i < nf; ++i) {
    ++ln;
    int k = 0;
    std::array<int, 3> t{};
    std::istringstream ls;
    if (!std::getline(in, line)) return bad(ln, "expected a face '3 a b c'");
    ls.str(line);
    if (!(ls >> k >> t[0] >> t[1] >> t[2]) || k != 3) return bad(ln, "expected a face '3 a b c'");
    for (int v : t)
      if (v < 0 || v >= nv) return bad(ln, "face index out of range");
    m.triangles.push_back(t);
  }
  return m;
}

}  // namespace tripod::io
