#pragma once
//! The project's CSV files: every table the tool writes is made here, with one precision policy, and
//! every numeric table it reads is read here.
//!
//! The precision policy, by the quantity a column holds (tripod/table.hpp):
//!   time    6 decimals         1 µs
//!   length  9 decimals         1 nm
//!   angle   9 decimals         1 nrad
//!   rate    9 significant digits (a float's value exactly; rates span decades)
//!   force   6 decimals         1 µN
//!   ratio   6 decimals
//!   count   an integer (exact to 2^53)
//! A number that is not finite is written nan, inf or -inf; the reader takes nan (a force where there is
//! no pose) and refuses an infinity.

#include <string>
#include <vector>

#include "tripod/result.hpp"
#include "tripod/table.hpp"

namespace tripod::io {

//! One number as the policy writes it.
std::string format_cell(double v, Quantity q);
//! The header line (no line end): the columns' names joined by commas.
std::string csv_header(const Columns& columns);
//! One line (no line end): row[0 .. columns.size()) in the columns' quantities.
std::string csv_line(const Columns& columns, const double* row);
//! A whole table: the header, then one line per row of `cells` (row-major, rows x columns numbers;
//! a count that is not a whole number of rows is an invalid_argument error).
Outcome<std::string> csv_text(const Columns& columns, const std::vector<double>& cells);

//! A whole table from records and the function that gives a record's row (a container of
//! columns.size() numbers): the header, then a line a record. A row of another size is an
//! invalid_argument error.
template <class Records, class RowOf>
Outcome<std::string> csv_table(const Columns& columns, const Records& records, RowOf row_of) {
  std::string s = csv_header(columns) + "\n";
  for (const auto& r : records) {
    const auto row = row_of(r);
    if (row.size() != columns.size())
      return Error{Error::Code::invalid_argument, "csv_table: a row of " + std::to_string(row.size()) + " numbers for " +
                                                      std::to_string(columns.size()) + " columns"};
    s += csv_line(columns, row.data()) + "\n";
  }
  return s;
}

//! A numeric table: named columns of equal length.
struct Table {
  std::vector<std::string> names;
  std::vector<std::vector<double>> cols;  //!< cols[j][row]
  std::vector<int> lines;                 //!< the line each row came from (1: the first), when read
  size_t rows() const { return cols.empty() ? 0 : cols.front().size(); }
  int index(const std::string& name) const;  //!< the column's index, -1 if absent
};

//! Reads a CSV with a header line and numbers below it ("nan" allowed: a force where there is no pose);
//! '#' starts a comment, blank lines are skipped.
//! Errors name the file and line: no header, a repeated column, a wrong field count, a field that is not
//! a number, no rows.
Outcome<Table> read_table_csv(const std::string& path);
Outcome<Table> parse_table_csv(const std::string& text, const std::string& path);

}  // namespace tripod::io
