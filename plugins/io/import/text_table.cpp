// SPDX-License-Identifier: Apache-2.0
#include "io/import/text_table.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>

namespace furrow::importer {

std::string trim(const std::string& s) {
  std::size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool parse_double(const std::string& text, double& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (errno != 0 || end != text.c_str() + text.size() || !std::isfinite(v)) return false;
  out = v;
  return true;
}

bool parse_int64(const std::string& text, long long& out) {
  if (text.empty()) return false;
  errno = 0;
  char* end = nullptr;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (errno != 0 || end != text.c_str() + text.size()) return false;
  out = v;
  return true;
}

long long to_ns(const std::string& text, const std::string& unit, bool* ok) {
  *ok = false;
  int exp10 = 0;  // digits of the unit below one second... as a power of ten to reach ns
  if (unit == "s") {
    exp10 = 9;
  } else if (unit == "ms") {
    exp10 = 6;
  } else if (unit == "us") {
    exp10 = 3;
  } else if (unit == "ns") {
    exp10 = 0;
  } else {
    throw ImportError("unknown time unit '" + unit + "' (expected s, ms, us or ns)");
  }
  // Exact decimal: integer part and up to `exp10` fraction digits; more digits are rounded.
  std::string t = text;
  bool neg = false;
  if (!t.empty() && (t[0] == '-' || t[0] == '+')) {
    neg = t[0] == '-';
    t = t.substr(1);
  }
  if (t.empty()) return 0;
  if (t.find_first_of("eE") != std::string::npos) {  // scientific: through double
    double v = 0;
    if (!parse_double(text, v)) return 0;
    *ok = true;
    return std::llround(v * std::pow(10.0, exp10));
  }
  const std::size_t dot = t.find('.');
  const std::string ip = t.substr(0, dot);
  const std::string fp = dot == std::string::npos ? "" : t.substr(dot + 1);
  if (ip.empty() && fp.empty()) return 0;
  for (char c : ip + fp) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return 0;
  }
  long long v = 0;
  if (!ip.empty()) {
    errno = 0;
    v = std::strtoll(ip.c_str(), nullptr, 10);
    if (errno == ERANGE) return 0;  // beyond int64
  }
  for (int k = 0; k < exp10; ++k) {
    if (v > 922337203685477580LL) return 0;  // would overflow int64
    v *= 10;
  }
  long long frac = 0;
  for (int k = 0; k < exp10; ++k) {
    frac = frac * 10 + (k < static_cast<int>(fp.size()) ? fp[k] - '0' : 0);
  }
  if (static_cast<int>(fp.size()) > exp10 && fp[exp10] >= '5') ++frac;
  v += frac;
  *ok = true;
  return neg ? -v : v;
}

namespace {

std::vector<std::string> split(const std::string& line, bool comma) {
  std::vector<std::string> cells;
  if (comma) {
    std::string cell;
    std::stringstream in(line);
    while (std::getline(in, cell, ',')) cells.push_back(trim(cell));
    if (!line.empty() && line.back() == ',') cells.emplace_back();
  } else {
    std::istringstream in(line);
    for (std::string w; in >> w;) cells.push_back(w);
  }
  return cells;
}

bool all_numbers(const std::vector<std::string>& cells) {
  for (const auto& c : cells) {
    double v;
    if (!parse_double(c, v)) return false;
  }
  return true;
}

// "p_RS_R_x [m]" -> "p_rs_r_x"; "#timestamp" -> "timestamp".
std::string bare_name(const std::string& name) {
  std::string n = trim(name);
  while (!n.empty() && n[0] == '#') n = trim(n.substr(1));
  const std::size_t b = n.find_first_of("[(");
  if (b != std::string::npos) n = trim(n.substr(0, b));
  return lower(n);
}

}  // namespace

TextTable read_table(const std::filesystem::path& file, const std::string& header) {
  std::ifstream in(file);
  if (!in) throw ImportError(file.string() + ": cannot open");
  TextTable t;
  t.file = file;
  std::string line, last_comment;
  int line_no = 0, last_comment_line = -1;
  bool comma = false, first = true;
  std::size_t width = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string s = trim(line);
    if (s.empty()) continue;
    if (s[0] == '#') {
      if (first) {
        last_comment = s;
        last_comment_line = line_no;
      }
      continue;
    }
    if (first) {
      first = false;
      comma = s.find(',') != std::string::npos;
      std::vector<std::string> cells = split(s, comma);
      // A `#` comment right above naming as many columns is the header (EuRoC, TUM's
      // "# timestamp tx ty tz qx qy qz qw"), and this row is data even if it holds file names.
      if (header == "auto" && last_comment_line == line_no - 1) {
        std::string c = trim(last_comment.substr(1));
        std::vector<std::string> names = split(c, comma);
        if (names.size() == cells.size() && !all_numbers(names)) t.header = names;
      }
      const bool is_header =
          header == "yes" || (header == "auto" && t.header.empty() && !all_numbers(cells));
      if (is_header) {
        t.header = cells;
        width = cells.size();
        continue;
      }
      width = cells.size();
      t.rows.push_back(std::move(cells));
      t.line_numbers.push_back(line_no);
      continue;
    }
    std::vector<std::string> cells = split(s, comma);
    if (cells.size() != width) {
      throw ImportError(file.string() + ":" + std::to_string(line_no) + ": " +
                        std::to_string(cells.size()) + " columns, expected " +
                        std::to_string(width) + " as on the first row");
    }
    t.rows.push_back(std::move(cells));
    t.line_numbers.push_back(line_no);
  }
  if (t.rows.empty()) throw ImportError(file.string() + ": no data rows");
  return t;
}

std::size_t TextTable::column(const std::string& spec, const std::string& what) const {
  const std::size_t width = rows.empty() ? header.size() : rows.front().size();
  long long k = 0;
  if (parse_int64(spec, k)) {
    if (k < 0 || static_cast<std::size_t>(k) >= width) {
      throw ImportError(file.string() + ": " + what + " column " + spec + " does not exist (" +
                        std::to_string(width) + " columns, counted from 0)");
    }
    return static_cast<std::size_t>(k);
  }
  const std::string want = bare_name(spec);
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (bare_name(header[i]) == want || lower(trim(header[i])) == lower(trim(spec))) return i;
  }
  std::string names;
  for (const auto& h : header) names += (names.empty() ? "" : ", ") + h;
  throw ImportError(file.string() + ": no column '" + spec + "' for " + what +
                    (header.empty() ? std::string(" (the file has no header: give the column "
                                                  "number, counted from 0)")
                                    : " (columns: " + names + ")"));
}

std::string TextTable::where(std::size_t row) const {
  return file.string() + ":" + std::to_string(line_numbers.at(row));
}

double TextTable::number(std::size_t row, std::size_t col) const {
  double v = 0;
  const std::string& c = rows.at(row).at(col);
  if (!parse_double(c, v)) {
    const std::string name = col < header.size() ? " '" + header[col] + "'" : "";
    throw ImportError(where(row) + ": column " + std::to_string(col) + name + ": '" + c +
                      "' is not a number");
  }
  return v;
}

long long TextTable::integer(std::size_t row, std::size_t col) const {
  long long v = 0;
  const std::string& c = rows.at(row).at(col);
  if (!parse_int64(c, v)) {
    double d = 0;
    if (parse_double(c, d) && d == std::floor(d) && std::fabs(d) < 9e15) return static_cast<long long>(d);
    const std::string name = col < header.size() ? " '" + header[col] + "'" : "";
    throw ImportError(where(row) + ": column " + std::to_string(col) + name + ": '" + c +
                      "' is not an integer");
  }
  return v;
}

}  // namespace furrow::importer
