// SPDX-License-Identifier: Apache-2.0
#include "furrow/params.hpp"

#include "furrow/packet.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace furrow {

const char* to_string(ParamType type) {
  switch (type) {
    case ParamType::kBool: return "bool";
    case ParamType::kInt: return "int";
    case ParamType::kDouble: return "double";
    case ParamType::kString: return "string";
    case ParamType::kDoubleList: return "list of double";
    case ParamType::kIntList: return "list of int";
    case ParamType::kStringList: return "list of string";
  }
  return "?";
}

namespace {
std::string format_double(double v) {
  std::ostringstream os;
  os.precision(12);
  os << v;
  std::string s = os.str();
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}
std::string quote_if_needed(const std::string& s) {
  if (s.empty() || s.find_first_of(":#{}[],&*?|<>=!%@`'\" ") != std::string::npos) {
    std::string q = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') q += '\\';
      q += c;
    }
    return q + "\"";
  }
  return s;
}
}  // namespace

namespace {
struct FormatVisitor {
  std::string operator()(bool b) const { return b ? "true" : "false"; }
  std::string operator()(std::int64_t i) const { return std::to_string(i); }
  std::string operator()(double d) const { return format_double(d); }
  std::string operator()(const std::string& s) const { return quote_if_needed(s); }
  template <class T>
  std::string operator()(const std::vector<T>& v) const {
    std::string out = "[";
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (i) out += ", ";
      out += (*this)(v[i]);
    }
    return out + "]";
  }
};
}  // namespace

std::string format_param_value(const ParamValue& value) { return std::visit(FormatVisitor{}, value); }

std::string check_param_value(const ParamInfo& info, const ParamValue& value) {
  auto in_range = [&](double x) -> std::string {
    if (!std::isfinite(x)) return "expected a finite number, got " + format_double(x);
    // A time in seconds becomes int64 nanoseconds somewhere: beyond kMaxStampSeconds it cannot
    // (a stamp of 1e12 s overflowed into -2^63), whatever range the node declared.
    if (info.unit == "s" && std::abs(x) > kMaxStampSeconds) {
      std::ostringstream os;
      os << "value " << format_double(x) << " s is too large for a time stamp or duration (at "
         << "most " << format_double(kMaxStampSeconds) << " s in magnitude, as int64 nanoseconds)";
      return os.str();
    }
    if ((info.min && x < *info.min) || (info.max && x > *info.max)) {
      std::ostringstream os;
      os << "value " << format_double(x) << " is out of range [";
      os << (info.min ? format_double(*info.min) : std::string("-inf")) << ", ";
      os << (info.max ? format_double(*info.max) : std::string("inf")) << "]";
      if (!info.unit.empty()) os << " " << info.unit;
      return os.str();
    }
    return "";
  };
  if (const auto* i = std::get_if<std::int64_t>(&value)) return in_range(static_cast<double>(*i));
  if (const auto* d = std::get_if<double>(&value)) return in_range(*d);
  if (const auto* s = std::get_if<std::string>(&value)) {
    if (!info.choices.empty() &&
        std::find(info.choices.begin(), info.choices.end(), *s) == info.choices.end()) {
      std::string msg = "value '" + *s + "' is not one of: ";
      for (std::size_t k = 0; k < info.choices.size(); ++k) {
        msg += (k ? ", " : "") + info.choices[k];
      }
      return msg;
    }
    return "";
  }
  auto check_list = [&](const auto& list) -> std::string {
    if (info.list_size && list.size() != *info.list_size) {
      return "expected a list of " + std::to_string(*info.list_size) + " elements, got " +
             std::to_string(list.size());
    }
    for (const auto& x : list) {
      if constexpr (std::is_arithmetic_v<std::decay_t<decltype(x)>>) {
        std::string e = in_range(static_cast<double>(x));
        if (!e.empty()) return "list element: " + e;
      }
    }
    return "";
  };
  if (const auto* v = std::get_if<std::vector<double>>(&value)) return check_list(*v);
  if (const auto* v = std::get_if<std::vector<std::int64_t>>(&value)) return check_list(*v);
  if (const auto* v = std::get_if<std::vector<std::string>>(&value)) return check_list(*v);
  return "";
}

}  // namespace furrow
