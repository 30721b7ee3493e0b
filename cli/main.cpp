// pmcsim: one binary, one subcommand per cli/cmd_*.cpp. Exit codes: 0 success,
// 2 bad usage or bad input, 1 runtime failure or internal error (pmc/core/error.hpp).
#include <cstdio>
#include <exception>
#include <iostream>

#include "command.hpp"
#include "pmc/core/error.hpp"

namespace {

void print_overview() {
  std::cout
      << "pmcsim — prospective motion correction simulator (VectOrient, IEEE TMI 2017)\n\n"
         "usage: pmcsim COMMAND [options]   (pmcsim COMMAND --help for details)\n\ncommands:\n";
  for (const auto& [name, cmd] : pmc::cli::registry())
    std::cout << "  " << name << std::string(name.size() < 12 ? 12 - name.size() : 1, ' ')
              << cmd.summary << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help" || std::string(argv[1]) == "-h") {
    print_overview();
    return argc < 2 ? 2 : 0;
  }
  const std::string name = argv[1];
  auto& reg = pmc::cli::registry();
  auto it = reg.find(name);
  if (it == reg.end()) {
    std::cerr << "pmcsim: unknown command '" << name << "' (pmcsim --help lists them)\n";
    return 2;
  }
  try {
    pmc::cli::Args args(name, std::vector<std::string>(argv + 2, argv + argc), it->second.flags);
    if (args.help()) {
      std::cout << it->second.usage << "\n";
      return 0;
    }
    return it->second.run(args);
  } catch (const pmc::Error& e) {
    std::cerr << "pmcsim " << name << ": " << e.what() << "\n";
    return pmc::exit_code(e.kind());
  } catch (const std::bad_alloc&) {
    std::cerr << "pmcsim " << name << ": out of memory\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "pmcsim " << name << ": " << e.what() << "\n";
    return 1;
  }
}
