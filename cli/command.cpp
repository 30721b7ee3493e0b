#include "command.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "pmc/core/error.hpp"

namespace pmc::cli {

std::map<std::string, Command>& registry() {
  static std::map<std::string, Command> commands;
  return commands;
}

Registrar::Registrar(Command c) { registry()[c.name] = std::move(c); }

Args::Args(std::string command, std::vector<std::string> argv, std::vector<std::string> flag_names)
    : command_(std::move(command)) {
  auto is_flag = [&](const std::string& n) {
    return std::ranges::find(flag_names, n) != flag_names.end();
  };
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    if (a == "--help" || a == "-h") {
      help_ = true;
      continue;
    }
    if (a.size() > 1 && a[0] == '-' &&
        !(a.size() > 1 && (std::isdigit(static_cast<unsigned char>(a[1])) || a[1] == '.'))) {
      std::string name = a;
      std::optional<std::string> value;
      if (auto eq = a.find('='); eq != std::string::npos && a.rfind("--", 0) == 0) {
        name = a.substr(0, eq);
        value = a.substr(eq + 1);
      }
      if (is_flag(name)) {
        if (value) throw bad_input(command_ + ": option " + name + " takes no value");
        flags_[name] = true;
        continue;
      }
      if (!value) {
        if (i + 1 >= argv.size()) throw bad_input(command_ + ": option " + name + " needs a value");
        value = argv[++i];
      }
      if (options_.contains(name)) throw bad_input(command_ + ": option " + name + " given twice");
      options_[name] = *value;
    } else {
      positionals_.push_back(a);
    }
  }
}

std::optional<std::string> Args::get(const std::string& name) {
  read_[name] = true;
  auto it = options_.find(name);
  if (it == options_.end()) return std::nullopt;
  return it->second;
}

std::string Args::get_or(const std::string& name, const std::string& fallback) {
  auto v = get(name);
  return v ? *v : fallback;
}

double Args::get_double(const std::string& name, double fallback) {
  auto v = get(name);
  if (!v) return fallback;
  char* end = nullptr;
  errno = 0;
  double d = std::strtod(v->c_str(), &end);
  if (end == v->c_str() || *end != '\0' || errno != 0 || !std::isfinite(d))
    throw bad_input(command_ + ": " + name + "=" + *v + " is not a finite number");
  return d;
}

long Args::get_int(const std::string& name, long fallback) {
  auto v = get(name);
  if (!v) return fallback;
  char* end = nullptr;
  errno = 0;
  long n = std::strtol(v->c_str(), &end, 10);
  if (end == v->c_str() || *end != '\0' || errno != 0)
    throw bad_input(command_ + ": " + name + "=" + *v + " is not an integer");
  return n;
}

bool Args::flag(const std::string& name) {
  read_[name] = true;
  return flags_.contains(name);
}

void Args::finish() const {
  for (const auto& [name, value] : options_)
    if (!read_.contains(name))
      throw bad_input(command_ + ": unknown option " + name + " (see pmcsim " + command_ +
                      " --help)");
  for (const auto& [name, value] : flags_)
    if (!read_.contains(name))
      throw bad_input(command_ + ": unknown option " + name + " (see pmcsim " + command_ +
                      " --help)");
}

}  // namespace pmc::cli
