// SPDX-License-Identifier: Apache-2.0
#pragma once
// Reading the text tables outside recordings come with: CSV (EuRoC, motion-capture logs, stamp
// files) and whitespace-separated lists (TUM `t x y z qx qy qz qw`, TUM RGB-D `rgb.txt`).
//
// A table is read whole (these files are small: 500 Hz motion capture for an hour is 1.8 M rows).
// Lines starting with `#` are comments, except that a `#` line directly before the first data
// row is taken as the header when it names the columns (EuRoC writes `#timestamp [ns],...`).
// The separator is a comma when the first data row has one, else whitespace. Every problem is an
// ImportError naming the file and the line.
#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace furrow::importer {

// Any malformed input; the message names the file and, where there is one, the line.
class ImportError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TextTable {
  std::filesystem::path file;
  std::vector<std::string> header;              // column names ("" when the file has none)
  std::vector<std::vector<std::string>> rows;   // cells, trimmed
  std::vector<int> line_numbers;                // 1-based line of each row

  // The column named `spec` (case-insensitive; "p_RS_R_x [m]" also answers to "p_RS_R_x"), or
  // with `spec` a number, that 0-based column. Throws ImportError listing the columns there are.
  std::size_t column(const std::string& spec, const std::string& what) const;
  // Cell (row, col) as a number; throws ImportError naming file:line, column and text.
  double number(std::size_t row, std::size_t col) const;
  // Cell as an int64 (exact, for nanosecond stamps and frame indices).
  long long integer(std::size_t row, std::size_t col) const;
  std::string where(std::size_t row) const;  // "file:line"
};

// Reads `file`. `header`: "auto" (the first non-comment row is a header if any cell of it is
// not a number, or the `#` line before it names as many columns), "yes" or "no".
TextTable read_table(const std::filesystem::path& file, const std::string& header = "auto");

// "12.5" -> 12.5; false for anything that is not entirely a finite number.
bool parse_double(const std::string& text, double& out);
bool parse_int64(const std::string& text, long long& out);

// Time in `unit` ("s", "ms", "us", "ns") -> int64 ns. Seconds are parsed digit by digit so that
// "1403636579.763555584" is exact; throws ImportError for an unknown unit.
long long to_ns(const std::string& text, const std::string& unit, bool* ok);

std::string trim(const std::string& s);
std::string lower(std::string s);

}  // namespace furrow::importer
