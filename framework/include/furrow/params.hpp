// SPDX-License-Identifier: Apache-2.0
#pragma once
// Node parameters: declared once in the node's contract (name, type, default, range, unit, doc),
// bound to a member of the node's Params struct, or of a core options struct the node uses as its
// Params or holds in it (Contract::with), so a default is written once, where the core library
// defines it. A member whose C++ type is no parameter type (cv::Size, an enum, an angle kept in
// radians but given in degrees) is bound with a ParamConverter or a list of enum names. The
// framework reads YAML, checks types and ranges, reports every bad key at once, and hands the node
// a filled Params by value.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <type_traits>
#include <variant>
#include <vector>

namespace furrow {

enum class ParamType { kBool, kInt, kDouble, kString, kDoubleList, kIntList, kStringList };

const char* to_string(ParamType type);

using ParamValue = std::variant<bool, std::int64_t, double, std::string, std::vector<double>,
                                std::vector<std::int64_t>, std::vector<std::string>>;

// YAML-like text of a value, as shown in `furrow nodes` and DOT.
std::string format_param_value(const ParamValue& value);

template <class M>
struct ParamTypeOf;
template <>
struct ParamTypeOf<bool> {
  static constexpr ParamType kType = ParamType::kBool;
};
template <>
struct ParamTypeOf<int> {
  static constexpr ParamType kType = ParamType::kInt;
};
template <>
struct ParamTypeOf<std::int64_t> {
  static constexpr ParamType kType = ParamType::kInt;
};
template <>
struct ParamTypeOf<unsigned> {  // e.g. a seed; give it .min(0)
  static constexpr ParamType kType = ParamType::kInt;
};
template <>
struct ParamTypeOf<float> {
  static constexpr ParamType kType = ParamType::kDouble;
};
template <>
struct ParamTypeOf<double> {
  static constexpr ParamType kType = ParamType::kDouble;
};
template <>
struct ParamTypeOf<std::string> {
  static constexpr ParamType kType = ParamType::kString;
};
template <>
struct ParamTypeOf<std::vector<double>> {
  static constexpr ParamType kType = ParamType::kDoubleList;
};
template <>
struct ParamTypeOf<std::vector<int>> {
  static constexpr ParamType kType = ParamType::kIntList;
};
template <>
struct ParamTypeOf<std::vector<std::int64_t>> {
  static constexpr ParamType kType = ParamType::kIntList;
};
template <>
struct ParamTypeOf<std::vector<std::string>> {
  static constexpr ParamType kType = ParamType::kStringList;
};

namespace detail {
template <class M>
ParamValue to_param_value(const M& m) {
  if constexpr (std::is_same_v<M, int> || std::is_same_v<M, unsigned>) {
    return static_cast<std::int64_t>(m);
  } else if constexpr (std::is_same_v<M, float>) {
    return static_cast<double>(m);
  } else if constexpr (std::is_same_v<M, std::vector<int>>) {
    return std::vector<std::int64_t>(m.begin(), m.end());
  } else {
    return m;
  }
}
template <class M>
void from_param_value(const ParamValue& v, M& m) {
  if constexpr (std::is_same_v<M, int> || std::is_same_v<M, unsigned>) {
    m = static_cast<M>(std::get<std::int64_t>(v));
  } else if constexpr (std::is_same_v<M, float>) {
    m = static_cast<float>(std::get<double>(v));
  } else if constexpr (std::is_same_v<M, std::vector<int>>) {
    const auto& src = std::get<std::vector<std::int64_t>>(v);
    m.assign(src.begin(), src.end());
  } else {
    m = std::get<M>(v);
  }
}
}  // namespace detail

// How a member of C++ type M is given in YAML as a parameter type V, both ways. Captureless lambdas
// convert to the function pointers, e.g. a square cv::Size given as one int:
//   constexpr ParamConverter<cv::Size, int> kSquareSize{
//       [](const cv::Size& s) { return s.width; }, [](const int& n) { return cv::Size(n, n); }};
template <class M, class V>
struct ParamConverter {
  V (*to_param)(const M&);    // the default shown by `furrow nodes`, from the member's default
  M (*from_param)(const V&);  // a checked YAML value into the member
};

// Everything the framework knows about one parameter.
struct ParamInfo {
  std::string name;
  std::string doc;
  std::string unit;  // SI unit or "" (e.g. "m", "rad", "px", "Hz")
  ParamType type = ParamType::kDouble;
  ParamValue default_value;
  std::optional<double> min, max;    // inclusive bounds on a number or on every list element
  std::vector<std::string> choices;  // allowed values of a string parameter, if not empty
  bool required = false;             // must be given in the graph (no meaningful default)
  std::optional<std::size_t> list_size;  // exact length of a list parameter
  // Writes a value of the declared type into a Params object (type-erased).
  std::function<void(void* params, const ParamValue& value)> assign;
};

// Chained setters returned by Contract::param().
class ParamBuilder {
 public:
  explicit ParamBuilder(ParamInfo& info) : info_(&info) {}
  ParamBuilder& unit(std::string u) {
    info_->unit = std::move(u);
    return *this;
  }
  ParamBuilder& range(double lo, double hi) {
    info_->min = lo;
    info_->max = hi;
    return *this;
  }
  ParamBuilder& min(double lo) {
    info_->min = lo;
    return *this;
  }
  ParamBuilder& max(double hi) {
    info_->max = hi;
    return *this;
  }
  ParamBuilder& choices(std::vector<std::string> c) {
    info_->choices = std::move(c);
    return *this;
  }
  ParamBuilder& required() {
    info_->required = true;
    return *this;
  }
  ParamBuilder& size(std::size_t n) {
    info_->list_size = n;
    return *this;
  }

 private:
  ParamInfo* info_;
};

// Returns "" if `value` satisfies `info`, else a message saying what was expected.
std::string check_param_value(const ParamInfo& info, const ParamValue& value);

}  // namespace furrow
