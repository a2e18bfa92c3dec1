#pragma once
//! A table's columns as data: each column's name and the quantity it holds. The files' text is made in
//! one place, io/csv.hpp, with one precision policy set by the quantity.

#include <string>
#include <vector>

namespace tripod {

//! What a column holds [its unit], which sets how io/csv.hpp writes it.
enum class Quantity {
  time,    //!< [s]
  length,  //!< [m]: lengths, positions, distances and errors
  angle,   //!< [rad]
  rate,    //!< [m/s, rad/s, ...]: rates, values that span decades
  force,   //!< [N]
  ratio,   //!< [1]: duties, progress, a clock's rate
  count,   //!< an integer: numbering, ticks, status words, flags
};

struct Column {
  std::string name;
  Quantity quantity;
};
using Columns = std::vector<Column>;

//! The trajectory's columns (plan --csv, simulate --csv): the time, the link lengths and their rates,
//! the gripper's point and the base's tilt, the link forces (io::kTrajectoryHeader).
inline const Columns& trajectory_columns() {
  using Q = Quantity;
  static const Columns c = {{"t", Q::time},      {"l1", Q::length}, {"l2", Q::length}, {"l3", Q::length}, {"l4", Q::length},
                            {"dl1", Q::rate},    {"dl2", Q::rate},  {"dl3", Q::rate},  {"dl4", Q::rate},  {"x", Q::length},
                            {"y", Q::length},    {"z", Q::length},  {"phi", Q::angle}, {"F1", Q::force},  {"F2", Q::force},
                            {"F3", Q::force},    {"F4", Q::force}};
  return c;
}

}  // namespace tripod
