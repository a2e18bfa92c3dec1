// The CSV tables' one writer and its precision policy (io/csv.hpp): each quantity's text by hand, the
// tables' headers against the ones the project publishes, what comes back through the reader, and
// the refusals.
#include "tripod/io/csv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "host/telemetry.hpp"
#include "sim/closed_loop.hpp"
#include "tripod/io/files.hpp"

namespace {

using tripod::Columns;
using tripod::Quantity;
using namespace tripod::io;

TEST(Csv, EachQuantityIsWrittenToItsUnit) {
  // time to 1 us, lengths and angles to 1 nm and 1 nrad, forces to 1 uN, ratios to 1e-6, rates to 9
  // significant digits, counts as whole numbers (rounded half to even by printf, as %.Nf is)
  EXPECT_EQ(format_cell(0.0005, Quantity::time), "0.000500");
  EXPECT_EQ(format_cell(12.3456789, Quantity::time), "12.345679");
  EXPECT_EQ(format_cell(1.23456789012, Quantity::length), "1.234567890");
  EXPECT_EQ(format_cell(-0.000012345678, Quantity::length), "-0.000012346");
  EXPECT_EQ(format_cell(0.3230000004, Quantity::angle), "0.323000000");
  EXPECT_EQ(format_cell(1.5e-7, Quantity::rate), "1.5e-07");
  EXPECT_EQ(format_cell(0.0123456789123, Quantity::rate), "0.0123456789");
  EXPECT_EQ(format_cell(1234.56789012, Quantity::force), "1234.567890");
  EXPECT_EQ(format_cell(0.5, Quantity::ratio), "0.500000");
  EXPECT_EQ(format_cell(4294967295.0, Quantity::count), "4294967295");
  EXPECT_EQ(format_cell(9007199254740992.0, Quantity::count), "9007199254740992");  // 2^53, exact
  EXPECT_EQ(format_cell(std::nan(""), Quantity::force), "nan");
  EXPECT_EQ(format_cell(-std::numeric_limits<double>::infinity(), Quantity::length), "-inf");
}

TEST(Csv, TheTablesHeadersAreThePublishedOnes) {
  // (the headers docs/protocol.md and the tool's help give, which readers of the files match on)
  EXPECT_EQ(csv_header(tripod::trajectory_columns()), kTrajectoryHeader);
  EXPECT_EQ(csv_header(host::telemetry_columns()), host::kTelemetryHeader);
  EXPECT_EQ(csv_header(sim::compare_columns()),
            "t,program_l1,program_l2,program_l3,program_l4,measured_l1,measured_l2,measured_l3,measured_l4,contour_error,"
            "progress,yaw,status");
  EXPECT_EQ(host::telemetry_columns().size(), host::telemetry_cells({}).size());
  EXPECT_EQ(sim::compare_columns().size(), sim::compare_row({}).size());
  EXPECT_EQ(tripod::trajectory_columns().size(), sim::measured_row({}).size());
}

TEST(Csv, WhatIsWrittenReadsBackToWithinHalfItsLastDigit) {
  const Columns c = {{"t", Quantity::time},   {"l", Quantity::length}, {"a", Quantity::angle}, {"r", Quantity::rate},
                     {"F", Quantity::force},  {"d", Quantity::ratio},  {"n", Quantity::count}};
  std::vector<double> cells;
  uint64_t s = 88172645463325252ull;  // xorshift: numbers over many decades, either sign
  auto next = [&] { s ^= s << 13, s ^= s >> 7, s ^= s << 17; return double(s >> 11) / double(1ull << 53); };
  const int rows = 2000;
  for (int k = 0; k < rows; ++k)
    cells.insert(cells.end(), {100 * next(), 2 * next() - 1, 6 * next() - 3, (next() - 0.5) * std::pow(10.0, 12 * next() - 8),
                               (next() - 0.5) * 2e4, next(), std::floor(1e12 * next())});
  auto text = csv_text(c, cells);
  ASSERT_TRUE(text.ok());
  auto t = parse_table_csv(*text, "table");
  ASSERT_TRUE(t.ok()) << t.error().message;
  ASSERT_EQ(t->rows(), size_t(rows));
  const double half[7] = {0.5e-6, 0.5e-9, 0.5e-9, 0, 0.5e-6, 0.5e-6, 0};
  for (int k = 0; k < rows; ++k)
    for (int j = 0; j < 7; ++j) {
      const double want = cells[size_t(7 * k + j)], got = t->cols[size_t(j)][size_t(k)];
      const double bound = j == 3 ? 5e-9 * std::abs(want) : half[j] * (1 + 1e-9) + 1e-15;  // (rates: 9 significant digits)
      EXPECT_LE(std::abs(got - want), bound) << c[size_t(j)].name << " row " << k << ": " << want << " read " << got;
    }
  EXPECT_EQ(t->lines.front(), 2);
  EXPECT_EQ(t->lines.back(), rows + 1);
}

TEST(Csv, ARowOfTheWrongSizeIsRefused) {
  const Columns c = {{"a", Quantity::length}, {"b", Quantity::length}};
  EXPECT_FALSE(csv_text(c, {1, 2, 3}).ok());
  EXPECT_FALSE(csv_text({}, {}).ok());
  EXPECT_EQ(*csv_text(c, {}), "a,b\n");
  EXPECT_EQ(*csv_text(c, {1, 2}), "a,b\n1.000000000,2.000000000\n");
  const std::vector<std::array<double, 3>> wide = {{1, 2, 3}};
  const auto r = csv_table(c, wide, [](const std::array<double, 3>& x) { return x; });
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().message.find("a row of 3 numbers for 2 columns"), std::string::npos) << r.error().message;
}

TEST(Csv, TheReaderSkipsCommentsAndKnowsEachRowsLine) {
  auto t = parse_table_csv("# a comment\na,b  # the header\n\n1,2\n# more\n3,nan # a force with no pose\n", "f.csv");
  ASSERT_TRUE(t.ok()) << t.error().message;
  ASSERT_EQ(t->rows(), 2u);
  EXPECT_EQ(t->names, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(t->lines, (std::vector<int>{4, 6}));
  EXPECT_TRUE(std::isnan(t->cols[1][1]));
  auto bad = parse_table_csv("a,b\n1,2\n3,inf\n", "f.csv");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("f.csv:3: b: expected a number"), std::string::npos) << bad.error().message;
}

}  // namespace
