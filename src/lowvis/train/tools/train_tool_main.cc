// Private stand-in for the lowvis CLI with only `train` and `eval patches`,
// used until they are registered in apps/lowvis/main.cc. Same exit codes.
#include <iostream>

#include <CLI/CLI.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"

namespace lowvis::cli {
void AddTrainCommand(CLI::App& app, Action* action);
void AddEvalPatchesCommand(CLI::App& eval, Action* action);
}  // namespace lowvis::cli

int main(int argc, char** argv) {
  using namespace lowvis::cli;
  CLI::App app{"lowvis train / eval patches"};
  app.name("lowvis");
  app.require_subcommand(1);
  Action action;
  AddTrainCommand(app, &action);
  CLI::App* eval = app.add_subcommand("eval", "Evaluations");
  eval->require_subcommand(1);
  AddEvalPatchesCommand(*eval, &action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);
    std::cerr << "lowvis: " << e.what() << "\n";
    return kExitUsage;
  }
  try {
    return action ? action() : kExitUsage;
  } catch (const UsageError& e) {
    std::cerr << "lowvis: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "lowvis: " << e.what() << "\n";
    return kExitFailure;
  }
}
