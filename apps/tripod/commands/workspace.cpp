// tripod workspace: the service area (Fig. 3): its volume and bounds, a point's membership, the
// boundary mesh and planar sections.
#include "commands.hpp"

#include <optional>

#include "tripod/io/files.hpp"

namespace tripod::cli {

namespace {

using nlohmann::json;

class WorkspaceCommand : public Command {
  std::string phi_, mesh_, section_, out_, contains_, branch_ = "working";
  int n_ = 256, mesh_n_ = 60;

  // the mesh to --mesh: into j and t
  void write_mesh(const Robot& rw, const PhiChoice& phi, json& j, std::string& t) const {
    const Mesh mesh = boundary_mesh(rw, phi, mesh_n_, terminal_progress("mesh"));
    auto w = io::write_mesh(mesh, mesh_);
    if (!w) throw RunError(w.error().message);
    j["mesh"] = {{"file", mesh_}, {"vertices", mesh.vertices.size()}, {"triangles", mesh.triangles.size()}};
    t += fmt("mesh: %zu vertices, %zu triangles -> %s\n", mesh.vertices.size(), mesh.triangles.size(), mesh_.c_str());
  }
  // the section axis = value to --out: into j and t
  void write_section(const Robot& rw, const PhiChoice& phi, char axis, double value, json& j, std::string& t) const {
    const Section s = section(rw, phi, axis, value);
    auto w = io::write_section_csv(s, out_);
    if (!w) throw RunError(w.error().message);
    size_t pts = 0;
    for (const auto& c : s.curves) pts += c.size();
    j["section"] = {{"file", out_}, {"axis", std::string(1, axis)}, {"value", value}, {"curves", s.curves.size()}, {"points", pts}};
    t += fmt("section %c = %.4f: %zu curve(s), %zu points -> %s\n", axis, value, s.curves.size(), pts, out_.c_str());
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
    const VolumeResult vr = volume(rw, phi, n_);
    json j{{"volume_m3", vr.volume}, {"error_estimate_m3", vr.error_estimate}, {"grid", vr.n},
           {"bounds", {{"min", to_json(vr.min)}, {"max", to_json(vr.max)}}},
           {"phi", phi ? json(*phi) : json(nullptr)}, {"phi_range", {r.phi_range.min, r.phi_range.max}},
           {"branch", branch_}};
    std::string t = fmt("service area %s: %.5f m^3 (error estimate %.1e m^3)\n",
                        phi ? fmt("at phi = %.4f rad", *phi).c_str() : "over every tilt", vr.volume, vr.error_estimate);
    if (phi && !r.phi_range.contains(*phi))
      t += fmt("phi is outside the range link 4 allows, [%.4f, %.4f] rad\n", r.phi_range.min, r.phi_range.max);
    t += "bounds " + vec(vr.min) + " .. " + vec(vr.max) + " m\n";
    if (point) {
      const Membership m = classify(rw, *point, phi);
      j["inside"] = m.inside;
      j["reasons"] = to_json(m.reasons);
      j["at_phi"] = m.phi;
      t += "point " + vec(*point) + (m.inside ? fmt(" is inside (at phi = %.4f rad)\n", m.phi)
                                              : fmt(" is outside; at the closest tilt, phi = %.4f rad:\n", m.phi) + list_violations(m.reasons, "  "));
    }
    if (!mesh_.empty()) write_mesh(rw, phi, j, t);
    if (axis) write_section(rw, phi, axis, value, j, t);
    emit(in.g, j, t);
    return 0;
  }
};

}  // namespace

std::unique_ptr<Command> make_workspace_command() { return std::make_unique<WorkspaceCommand>(); }

}  // namespace tripod::cli
