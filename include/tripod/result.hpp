#pragma once
//! Errors as values: the core never throws.

#include <string>
#include <utility>
#include <variant>

namespace tripod {

//! An error the core reports: a machine-readable code and a readable one-line message.
struct Error {
  enum class Code {
    invalid_argument,   //!< a value that is not finite or out of its domain
    invalid_robot,      //!< a robot description that cannot describe a machine
    not_assemblable,    //!< link lengths that no configuration realises
    singular,           //!< a configuration where a Jacobian cannot be inverted
    not_reachable,      //!< a target outside the service area
    internal,           //!< a result that failed its own post-check
  };
  Code code;
  std::string message;
};

//! Either a value or an Error (a small stand-in for C++23 std::expected).
template <class T>
class Outcome {
 public:
  Outcome(T value) : v_(std::move(value)) {}          // NOLINT: implicit by design
  Outcome(Error error) : v_(std::move(error)) {}      // NOLINT: implicit by design
  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }
  const T& value() const { return std::get<0>(v_); }
  T& value() { return std::get<0>(v_); }
  const T& operator*() const { return value(); }
  const T* operator->() const { return &value(); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

}  // namespace tripod
