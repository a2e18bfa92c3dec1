// tripod workspace: the service area (Fig. 3): its volume and bounds, a point's membership, the
// boundary mesh and planar sections.
#include "commands.hpp"

#include <optional>

#include "tripod/io/files.hpp"

namespace tripod::cli {

namespace {

using nlohmann::json;

// what workspace answers: the volume at the tilt asked for, a point's membership, the files written
struct WorkspaceAnswer {
  VolumeResult vr;
  PhiChoice phi;
  Range phi_range;
  std::string branch;
  std::optional<std::pair<Vec3, Membership>> point;
  std::optional<std::string> mesh_file;
  size_t mesh_vertices = 0, mesh_triangles = 0;
  std::optional<std::string> section_file;
  char axis = 0;
  double value = 0;
  size_t curves = 0, points = 0;
};

json workspace_json(const WorkspaceAnswer& a) {
  const VolumeResult& vr = a.vr;
  json j{{"volume_m3", vr.volume}, {"error_estimate_m3", vr.error_estimate}, {"grid", vr.n},
         {"bounds", {{"min", to_json(vr.min)}, {"max", to_json(vr.max)}}},
         {"phi", a.phi ? json(*a.phi) : json(nullptr)}, {"phi_range", {a.phi_range.min, a.phi_range.max}},
         {"branch", a.branch}};
  if (a.point) {
    const Membership& m = a.point->second;
    j["inside"] = m.inside;
    j["reasons"] = to_json(m.reasons);
    j["at_phi"] = m.phi;
  }
  if (a.mesh_file) j["mesh"] = {{"file", *a.mesh_file}, {"vertices", a.mesh_vertices}, {"triangles", a.mesh_triangles}};
  if (a.section_file)
    j["section"] = {{"file", *a.section_file}, {"axis", std::string(1, a.axis)}, {"value", a.value}, {"curves", a.curves}, {"points", a.points}};
  return j;
}

std::string workspace_text(const WorkspaceAnswer& a) {
  const VolumeResult& vr = a.vr;
  std::string t = fmt("service area %s: %.5f m^3 (error estimate %.1e m^3)\n",
                      a.phi ? fmt("at phi = %.4f rad", *a.phi).c_str() : "over every tilt", vr.volume, vr.error_estimate);
  if (a.phi && !a.phi_range.contains(*a.phi))
    t += fmt("phi is outside the range link 4 allows, [%.4f, %.4f] rad\n", a.phi_range.min, a.phi_range.max);
  t += "bounds " + vec(vr.min) + " .. " + vec(vr.max) + " m\n";
  if (a.point) {
    const auto& [p, m] = *a.point;
    t += "point " + vec(p) + (m.inside ? fmt(" is inside (at phi = %.4f rad)\n", m.phi)
                                       : fmt(" is outside; at the closest tilt, phi = %.4f rad:\n", m.phi) + list_violations(m.reasons, "  "));
  }
  if (a.mesh_file) t += fmt("mesh: %zu vertices, %zu triangles -> %s\n", a.mesh_vertices, a.mesh_triangles, a.mesh_file->c_str());
  if (a.section_file)
    t += fmt("section %c = %.4f: %zu curve(s), %zu points -> %s\n", a.axis, a.value, a.curves, a.points, a.section_file->c_str());
  return t;
}

class WorkspaceCommand : public Command {
  std::string phi_, mesh_, section_, out_, contains_, branch_ = "working";
  int n_ = 256, mesh_n_ = 60;

  // the mesh to --mesh
  void write_mesh(const Robot& rw, WorkspaceAnswer& a) const {
    const Mesh mesh = boundary_mesh(rw, a.phi, mesh_n_, terminal_progress("mesh"));
    auto w = io::write_mesh(mesh, mesh_);
    if (!w) throw RunError(w.error().message);
    a.mesh_file = mesh_, a.mesh_vertices = mesh.vertices.size(), a.mesh_triangles = mesh.triangles.size();
  }
  // the section a.axis = a.value to --out
  void write_section(const Robot& rw, WorkspaceAnswer& a) const {
    const Section s = section(rw, a.phi, a.axis, a.value);
    auto w = io::write_section_csv(s, out_);
    if (!w) throw RunError(w.error().message);
    for (const auto& c : s.curves) a.points += c.size();
    a.section_file = out_, a.curves = s.curves.size();
  }

 public:
  void options(CLI::App& s) override {
    s.add_option("--phi", phi_, "one tilt [rad]; default: every tilt link 4 allows");
    s.add_option("--branch", branch_, "the assembly: working (the machine's) or mirror (behind the base)")
        ->check(CLI::IsMember({"working", "mirror"}))->capture_default_str();
    s.add_option("--mesh", mesh_, "write the boundary mesh (.ply or .obj)");
    s.add_option("--mesh-n", mesh_n_, "mesh grid cells per axis")->check(CLI::Range(8, 200));
    s.add_option("--section", section_, "a planar section: z=Z, x=X or y=Y [m]");
    s.add_option("--out", out_, "CSV file for --section");
    s.add_option("--contains", contains_, "X,Y,Z: is this point inside, and if not, why");
    s.add_option("--n", n_, "volume grid cells per axis")->check(CLI::Range(8, 2048));
  }
  int run(const Invocation& in) override {
    if (in.given("--mesh-n") && mesh_.empty()) throw UsageError("--mesh-n needs --mesh FILE");
    const Robot r = load(in.g);
    // the mirror branch only when asked for: the machine works on the branch it is assembled in
    Robot rw = r;
    if (branch_ == "mirror") rw.spec.assembly = Branch::mirror;
    PhiChoice phi;
    if (!phi_.empty()) phi = parse_number("--phi", phi_, kMaxRadians);
    if (!section_.empty() && out_.empty()) throw UsageError("--section needs --out FILE");
    if (section_.empty() && !out_.empty()) throw UsageError("--out needs --section");
    char axis = 0;
    double value = 0;
    if (!section_.empty()) {
      if (section_.size() < 3 || section_[1] != '=' || std::string("xyz").find(section_[0]) == std::string::npos)
        throw UsageError("--section: expected z=Z, x=X or y=Y, got '" + section_ + "'");
      axis = section_[0];
      value = parse_number("--section", section_.substr(2), kMaxMetres);
    }
    std::optional<Vec3> point;
    if (!contains_.empty()) {
      const auto p = parse_list("--contains", contains_, 3, kMaxMetres);
      point = Vec3(p[0], p[1], p[2]);
    }
    WorkspaceAnswer a;
    a.vr = volume(rw, phi, n_), a.phi = phi, a.phi_range = r.phi_range, a.branch = branch_;
    if (point) a.point.emplace(*point, classify(rw, *point, phi));
    a.axis = axis, a.value = value;
    if (!mesh_.empty()) write_mesh(rw, a);
    if (axis) write_section(rw, a);
    emit(in.g, workspace_json(a), workspace_text(a));
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_workspace_command() { return std::make_unique<WorkspaceCommand>(); }

}  // namespace tripod::cli
