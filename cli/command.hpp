#pragma once
// Subcommand registry and a small argument reader shared by the cli/cmd_*.cpp files.
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace pmc::cli {

// Parsed command line of one subcommand: options (--name value, --name=value, -o value),
// boolean flags, and positionals. Unknown or unread options are reported by finish().
class Args {
 public:
  Args(std::string command, std::vector<std::string> argv, std::vector<std::string> flag_names);

  std::optional<std::string> get(const std::string& name);  // "--motion" or "-o"
  std::string get_or(const std::string& name, const std::string& fallback);
  double get_double(const std::string& name, double fallback);
  long get_int(const std::string& name, long fallback);
  bool flag(const std::string& name);
  const std::vector<std::string>& positionals() const { return positionals_; }
  bool help() const { return help_; }
  // Throws pmc::Error (bad input) naming the first option that no code read.
  void finish() const;
  const std::string& command() const { return command_; }

 private:
  std::string command_;
  std::map<std::string, std::string> options_;
  std::map<std::string, bool> flags_;
  std::vector<std::string> positionals_;
  mutable std::map<std::string, bool> read_;
  bool help_ = false;
};

struct Command {
  std::string name;
  std::string summary;             // one line for `pmcsim --help`
  std::string usage;               // full text for `pmcsim NAME --help`
  std::vector<std::string> flags;  // options that take no value, e.g. "--fast"
  std::function<int(Args&)> run;
};

std::map<std::string, Command>& registry();

struct Registrar {
  explicit Registrar(Command c);
};

}  // namespace pmc::cli

#define PMC_CONCAT_INNER(a, b) a##b
#define PMC_CONCAT(a, b) PMC_CONCAT_INNER(a, b)
#define PMC_REGISTER_COMMAND(...)                                           \
  static const ::pmc::cli::Registrar PMC_CONCAT(pmc_registrar_, __LINE__) { \
    ::pmc::cli::Command { __VA_ARGS__ }                                     \
  }
