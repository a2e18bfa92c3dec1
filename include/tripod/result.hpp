#pragma once
//! Errors as values. The core, io, host and sim report a failure as an Error: a call that can fail
//! returns an Outcome<T> (Outcome<void> when there is no value); an object that runs over many calls (a
//! host::Session, a host::MoveRun, a sim::Pil) keeps the Error that ended it, empty until then. Only the
//! command line's edge throws; the DCU's freestanding code answers a status value (dcu::Result).

#include <optional>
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
    // the host's and the simulators' (a link, a DCU, an emulator)
    link,               //!< no link, no answer, or a link lost (a transport, a DCU, an emulator gone silent)
    refused,            //!< refused by the DCU or the host's own rules: a HELLO, a robot, a command, knots
    fault,              //!< the machine faulted: the DCU went to its safe state
    timeout,            //!< a wait that ran out while the link was up
    stopped,            //!< ended by the caller (a signal, a stop())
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

//! Success without a value, or an Error.
template <>
class Outcome<void> {
 public:
  Outcome() = default;
  Outcome(Error error) : e_(std::move(error)), failed_(true) {}  // NOLINT: implicit by design
  bool ok() const { return !failed_; }
  explicit operator bool() const { return ok(); }
  const Error& error() const { return e_; }

 private:
  Error e_{Error::Code::internal, {}};
  bool failed_ = false;
};

//! An error's message, or an empty text when there is none.
inline std::string message_of(const std::optional<Error>& e) { return e ? e->message : std::string(); }

//! The name of an error's code, as the JSON answers and the Python module's exceptions carry it.
inline const char* code_name(Error::Code c) {
  switch (c) {
    case Error::Code::invalid_argument: return "invalid_argument";
    case Error::Code::invalid_robot: return "invalid_robot";
    case Error::Code::not_assemblable: return "not_assemblable";
    case Error::Code::singular: return "singular";
    case Error::Code::not_reachable: return "not_reachable";
    case Error::Code::internal: return "internal";
    case Error::Code::link: return "link";
    case Error::Code::refused: return "refused";
    case Error::Code::fault: return "fault";
    case Error::Code::timeout: return "timeout";
    case Error::Code::stopped: return "stopped";
  }
  return "internal";
}

}  // namespace tripod
