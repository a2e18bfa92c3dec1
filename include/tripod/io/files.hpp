#pragma once
//! Reading and writing the project's data files: readings (CSV), meshes (PLY, OBJ), sections (CSV).

#include <string>
#include <vector>

#include "tripod/analysis.hpp"
#include "tripod/identify.hpp"
#include "tripod/workspace.hpp"

namespace tripod::io {

//! Readings CSV: a header naming the columns l1,l2,l3,l4,x,y,z,phi (any order), one reading per line,
//! '#' starts a comment. Errors name the file and line.
Outcome<std::vector<Reading>> load_readings(const std::string& path);

//! Writes a mesh as ASCII PLY (.ply) or Wavefront OBJ (.obj), chosen by the extension.
Outcome<bool> write_mesh(const Mesh& mesh, const std::string& path);

//! Writes section curves as CSV "curve,x,y,z": consecutive rows of one curve form a polyline.
Outcome<bool> write_section_csv(const Section& s, const std::string& path);

//! The header every trajectory CSV of the project has (SI units; dl are rod rates).
inline constexpr const char* kTrajectoryHeader = "t,l1,l2,l3,l4,dl1,dl2,dl3,dl4,x,y,z,phi,F1,F2,F3,F4";

//! Writes a trajectory sampled every dt [s] (and at T) with its link forces as CSV.
Outcome<bool> write_trajectory_csv(const Robot& r, const Trajectory& tr, double payload, double dt, const std::string& path);

}  // namespace tripod::io
