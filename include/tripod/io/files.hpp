#pragma once
//! Reading and writing the project's data files: readings (CSV), meshes (PLY, OBJ), sections (CSV),
//! trajectories (CSV). The tables' text itself, and the numeric tables' reader, are io/csv.hpp's.

#include <string>
#include <vector>

#include "tripod/analysis.hpp"
#include "tripod/io/csv.hpp"
#include "tripod/identify.hpp"
#include "tripod/workspace.hpp"

namespace tripod::io {

//! Read limits: every input is a regular file of at most this many bytes, well above what the tool
//! itself writes (a robot file is some 2 kB; a trajectory CSV of 10^6 samples some 200 MB).
inline constexpr size_t kMaxRobotFileBytes = size_t(1) << 20;     // 1 MiB
inline constexpr size_t kMaxReadingsBytes = size_t(64) << 20;     // 64 MiB
inline constexpr size_t kMaxTableBytes = size_t(512) << 20;       // 512 MiB: CSVs, meshes
inline constexpr size_t kMaxJsonBytes = size_t(64) << 20;         // 64 MiB
inline constexpr int kMaxJsonDepth = 64;                          // nesting of arrays and objects
inline constexpr int kMaxColumns = 1024;                          // a CSV's columns (the tool writes 17)

//! The whole of an input file. Refused before anything is read unless it is a regular file (a FIFO,
//! a device, a directory is an error, so that nothing blocks or runs without end) of at most max_bytes.
Outcome<std::string> read_input(const std::string& path, size_t max_bytes);

//! Writes an output file whole or not at all: into a temporary file beside it, flushed, synced and
//! checked, then renamed into place, so that a full disk or a failed write is an error and leaves an
//! old file whole. A path that names an existing device or FIFO (/dev/stdout, say) is written
//! directly, every byte checked; a FIFO with no reader is an error, not a wait.
Outcome<bool> write_output(const std::string& path, const std::string& content);

//! The deepest nesting of arrays and objects in a JSON text (strings skipped), without parsing it: a
//! guard before a recursive parse.
int json_depth(const std::string& text);

//! Readings CSV: a header naming the columns l1,l2,l3,l4,x,y,z,phi (any order), one reading per line,
//! '#' starts a comment. Errors name the file and line.
Outcome<std::vector<Reading>> load_readings(const std::string& path);
//! The same from a text (`path` names it in the errors): the parser alone, for the fuzzer.
Outcome<std::vector<Reading>> parse_readings(const std::string& text, const std::string& path);

//! Writes a mesh as ASCII PLY (.ply) or Wavefront OBJ (.obj), chosen by the extension.
Outcome<bool> write_mesh(const Mesh& mesh, const std::string& path);

//! Writes section curves as CSV "curve,x,y,z": consecutive rows of one curve form a polyline.
Outcome<bool> write_section_csv(const Section& s, const std::string& path);

//! The header every trajectory CSV of the project has (SI units; dl are rod rates): the names of
//! trajectory_columns() (tripod/table.hpp).
inline constexpr const char* kTrajectoryHeader = "t,l1,l2,l3,l4,dl1,dl2,dl3,dl4,x,y,z,phi,F1,F2,F3,F4";

//! The first line of a file (without its line end; at most 1 MiB of it is read), with read_input's
//! checks; an error if it cannot be read.
Outcome<std::string> first_line(const std::string& path);

//! A trajectory sampled every dt [s] (and at T) with its link forces, as kTrajectoryHeader's columns
//! (forces NaN where the pose is singular).
Table trajectory_table(const Robot& r, const Trajectory& tr, double payload, double dt);

//! Writes a trajectory sampled every dt [s] (and at T) with its link forces as CSV (trajectory_columns()).
Outcome<bool> write_trajectory_csv(const Robot& r, const Trajectory& tr, double payload, double dt, const std::string& path);

//! Reads a triangle mesh from ASCII PLY as write_mesh() writes it (vertex x y z, faces of 3).
Outcome<Mesh> read_mesh_ply(const std::string& path);
Outcome<Mesh> parse_mesh_ply(const std::string& text, const std::string& path);

}  // namespace tripod::io
