#include "tripod/io/csv.hpp"

#include <cmath>
#include <cstdio>

namespace tripod::io {

namespace {

// appends v to out as the policy writes a q
void append(std::string& out, double v, Quantity q) {
  char b[64];
  int n = 0;
  switch (q) {
    case Quantity::time:
    case Quantity::force:
    case Quantity::ratio: n = std::snprintf(b, sizeof b, "%.6f", v); break;
    case Quantity::length:
    case Quantity::angle: n = std::snprintf(b, sizeof b, "%.9f", v); break;
    case Quantity::rate: n = std::snprintf(b, sizeof b, "%.9g", v); break;
    case Quantity::count: n = std::snprintf(b, sizeof b, "%.0f", v); break;
  }
  out.append(b, size_t(n));
}

}  // namespace

std::string format_cell(double v, Quantity q) {
  std::string s;
  append(s, v, q);
  return s;
}

std::string csv_header(const Columns& columns) {
  std::string s;
  for (size_t j = 0; j < columns.size(); ++j) s += (j ? "," : "") + columns[j].name;
  return s;
}

std::string csv_line(const Columns& columns, const double* row) {
  std::string s;
  s.reserve(16 * columns.size());
  for (size_t j = 0; j < columns.size(); ++j) {
    if (j) s += ',';
    append(s, row[j], columns[j].quantity);
  }
  return s;
}

Outcome<std::string> csv_text(const Columns& columns, const std::vector<double>& cells) {
  if (columns.empty() || cells.size() % columns.size() != 0)
    return Error{Error::Code::invalid_argument, "csv_text: " + std::to_string(cells.size()) + " numbers are not rows of " +
                                                    std::to_string(columns.size()) + " columns"};
  std::string s = csv_header(columns) + "\n";
  s.reserve(s.size() + 16 * cells.size());
  for (size_t k = 0; k < cells.size(); k += columns.size()) s += csv_line(columns, cells.data() + k) + "\n";
  return s;
}

}  // namespace tripod::io
