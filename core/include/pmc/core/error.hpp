#pragma once
// The one project exception type (host libraries only; firmware/ never throws).
// Messages name the parameter, the value, the unit and what was expected, e.g.
//   "protocol: te_ms=12 must be < tr_ms=10".
// Every error has one of three kinds, chosen where it is thrown (there is no default):
//   bad input  the user's input or usage is wrong (a file, an option, a value)   -> CLI exit 2
//   runtime    the environment failed (I/O, memory, sockets, a third-party call) -> CLI exit 1
//   internal   pmcsim broke one of its own invariants (a bug, whatever the input) -> CLI exit 1,
//              the message starting "internal error: "
#include <stdexcept>
#include <string>

namespace pmc {

enum class ErrorKind {
  kBadInput,
  kRuntime,
  kInternal,
};

class Error : public std::runtime_error {
 public:
  Error(ErrorKind kind, const std::string& what) : std::runtime_error(what), kind_(kind) {}
  ErrorKind kind() const noexcept { return kind_; }

 private:
  ErrorKind kind_;
};

inline Error bad_input(const std::string& what) { return Error(ErrorKind::kBadInput, what); }
inline Error runtime_failure(const std::string& what) { return Error(ErrorKind::kRuntime, what); }
inline Error internal_error(const std::string& what) {
  return Error(ErrorKind::kInternal, "internal error: " + what);
}

// The CLI's exit code for an error of `kind`: 2 for bad input, 1 otherwise.
constexpr int exit_code(ErrorKind kind) { return kind == ErrorKind::kBadInput ? 2 : 1; }

}  // namespace pmc
