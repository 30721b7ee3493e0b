#include <iostream>

#include "command.hpp"

namespace {
int run_version(pmc::cli::Args& args) {
  args.finish();
  std::cout << "pmcsim 0.1.0\n";
  return 0;
}
}  // namespace

PMC_REGISTER_COMMAND("version", "print the version", "usage: pmcsim version", {}, run_version);
