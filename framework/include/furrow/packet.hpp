// SPDX-License-Identifier: Apache-2.0
#pragma once
// Packet: an immutable, timestamped, type-erased message shared between consumers without copies.
//
// Time is int64 nanoseconds on the dataset or sensor clock. The payload is held by
// shared_ptr<const T>: once made, nobody mutates it (a cv::Mat inside is never written in place).
// Types are identified by their stable message-type name (MessageTraits<T>::kName), not by RTTI,
// because plugins are loaded with RTLD_LOCAL and hidden symbols, where typeid does not match
// across libraries.
#include <cstdint>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>

namespace furrow {

using Timestamp = std::int64_t;  // nanoseconds
constexpr Timestamp kNanosPerSecond = 1'000'000'000;
inline double to_seconds(Timestamp t) { return static_cast<double>(t) * 1e-9; }
// The largest |seconds| accepted from user input (parameters with unit "s", scenario and dataset
// times): half the int64 nanosecond range (about 146 years, beyond any Unix time stamp of this
// century), so that a stamp plus a duration still fits.
inline constexpr double kMaxStampSeconds = 4.6e9;
// Seconds -> ns. Saturates at the int64 range (a double outside it has no int64 value and the
// plain cast is undefined: 1e12 s used to give stamps of -2^63); NaN gives 0. Input from users
// is checked against kMaxStampSeconds before it gets here (seconds_to_ns).
inline Timestamp from_seconds(double s) {
  if (!(s == s)) return 0;
  const double ns = s * 1e9 + (s >= 0 ? 0.5 : -0.5);
  if (ns >= 9.2233720368547748e18) return INT64_MAX;
  if (ns <= -9.2233720368547748e18) return INT64_MIN;
  return static_cast<Timestamp>(ns);
}
// Checked conversion for user input: false (and `out` untouched) if `s` is not finite or beyond
// kMaxStampSeconds.
inline bool seconds_to_ns(double s, Timestamp& out) {
  if (!(s >= -kMaxStampSeconds && s <= kMaxStampSeconds)) return false;
  out = from_seconds(s);
  return true;
}

// Specialize with FURROW_MESSAGE_TYPE(T, "Name") to give a message type its stable name.
template <class T>
struct MessageTraits;

template <class T, class = void>
struct HasMessageTraits : std::false_type {};
template <class T>
struct HasMessageTraits<T, std::void_t<decltype(MessageTraits<T>::kName)>> : std::true_type {};

template <class T>
constexpr std::string_view message_type_name() {
  static_assert(HasMessageTraits<T>::value,
                "message type has no name: add FURROW_MESSAGE_TYPE(T, \"Name\") next to its definition");
  return MessageTraits<T>::kName;
}

// Input ports declared with this type accept packets of any message type (recorders, bridges).
struct AnyMessage {};

class PacketTypeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Packet {
 public:
  Packet() = default;

  template <class T>
  static Packet make(Timestamp stamp, T value) {
    Packet p;
    p.data_ = std::make_shared<const T>(std::move(value));
    p.type_ = message_type_name<T>();
    p.stamp_ = stamp;
    return p;
  }
  template <class T>
  static Packet share(Timestamp stamp, std::shared_ptr<const T> value) {
    Packet p;
    p.data_ = std::move(value);
    p.type_ = message_type_name<T>();
    p.stamp_ = stamp;
    return p;
  }

  bool empty() const { return data_ == nullptr; }
  Timestamp stamp() const { return stamp_; }
  std::string_view type_name() const { return type_; }

  template <class T>
  bool holds() const {
    return data_ && type_ == message_type_name<T>();
  }
  // Precondition: holds<T>(). Throws PacketTypeError naming both types otherwise.
  template <class T>
  const T& get() const {
    if (!holds<T>()) {
      throw PacketTypeError("packet holds '" + std::string(type_) + "', not '" +
                            std::string(message_type_name<T>()) + "'");
    }
    return *static_cast<const T*>(data_.get());
  }
  template <class T>
  const T* get_if() const {
    return holds<T>() ? static_cast<const T*>(data_.get()) : nullptr;
  }
  template <class T>
  std::shared_ptr<const T> shared() const {
    return holds<T>() ? std::static_pointer_cast<const T>(data_) : nullptr;
  }
  // The same payload under another stamp (no copy).
  Packet at(Timestamp stamp) const {
    Packet p = *this;
    p.stamp_ = stamp;
    return p;
  }

 private:
  std::shared_ptr<const void> data_;
  std::string_view type_;
  Timestamp stamp_ = 0;
};

}  // namespace furrow

#define FURROW_MESSAGE_TYPE(Type, Name)                    \
  namespace furrow {                                       \
  template <>                                              \
  struct MessageTraits<Type> {                             \
    static constexpr const char* kName = Name;             \
  };                                                       \
  }

FURROW_MESSAGE_TYPE(furrow::AnyMessage, "Any")
