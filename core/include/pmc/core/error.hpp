#pragma once
// The one project exception type (host libraries only; firmware/ never throws).
// Messages name the parameter, the value, the unit and what was expected, e.g.
//   "protocol: te_ms=12 must be < tr_ms=10".
#include <stdexcept>
#include <string>

namespace pmc {

enum class ErrorKind {
  kBadInput,  // the user's input or usage is wrong -> CLI exit code 2
  kRuntime,   // the environment failed (I/O, sockets, third-party) -> CLI exit code 1
};

class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what, ErrorKind kind = ErrorKind::kBadInput)
      : std::runtime_error(what), kind_(kind) {}
  ErrorKind kind() const noexcept { return kind_; }

 private:
  ErrorKind kind_;
};

inline Error bad_input(const std::string& what) { return Error(what, ErrorKind::kBadInput); }
inline Error runtime_failure(const std::string& what) { return Error(what, ErrorKind::kRuntime); }

}  // namespace pmc
