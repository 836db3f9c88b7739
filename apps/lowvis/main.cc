// lowvis command-line tool: parses arguments and dispatches to a command.
// Exit codes: 0 success, 1 data or run-time failure, 2 usage error.
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "cli_common.h"
#include "commands.h"
#include "lowvis/core/error.h"
#include "lowvis/features/learned/learned_descriptor.h"

int main(int argc, char** argv) {
  using namespace lowvis::cli;
  CLI::App app{"lowvis: low-level computer vision for resource-limited devices"};
  app.name("lowvis");
  app.require_subcommand(1);
  app.set_version_flag("--version", "lowvis 0.1.0");
  Action action;
  // Before the commands are defined: their --descriptor checks list every name.
  lowvis::RegisterLearnedDescriptors();
  AddLinesCommand(app, &action);
  AddVpCommand(app, &action);
  AddFeaturesCommand(app, &action);
  AddMatchCommand(app, &action);
  AddMakeSequencesCommand(app, &action);
  AddTrainCommand(app, &action);
  CLI::App* bench = app.add_subcommand("bench", "Speed benchmarks against the OpenCV baselines");
  bench->require_subcommand(1);
  AddBenchLinesCommand(*bench, &action);
  AddBenchFeaturesCommand(*bench, &action);
  AddBenchMatchCommand(*bench, &action);
  CLI::App* eval = app.add_subcommand("eval", "Accuracy evaluations on real data");
  eval->require_subcommand(1);
  AddEvalLinesCommand(*eval, &action);
  AddEvalVpCommand(*eval, &action);
  AddEvalMatchingCommand(*eval, &action);
  AddEvalPatchesCommand(*eval, &action);
  AddPlaceCommand(app, &action);
  AddVocabCommand(app, &action);
  AddMakeRgbdCommand(app, &action);
  AddSlamCommand(app, &action);
  AddDemoCommand(app, &action);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::string message = e.what();
    // CLI11 checks for a missing subcommand before unexpected arguments, so a
    // misspelt subcommand would be reported as "A subcommand is required".
    const std::vector<std::string> extras = app.remaining(true);
    if (dynamic_cast<const CLI::RequiredError*>(&e) != nullptr && !extras.empty()) {
      message = "unknown subcommand or argument '" + extras.front() + "'";
    }
    std::cerr << "lowvis: " << message << "\nRun 'lowvis --help' for usage.\n";
    return kExitUsage;
  }
  try {
    return action ? action() : kExitUsage;
  } catch (const UsageError& e) {
    std::cerr << "lowvis: " << e.what() << "\n";
    return kExitUsage;
  } catch (const lowvis::IoError& e) {
    std::cerr << "lowvis: " << e.what() << "\n";
    return kExitFailure;
  } catch (const std::exception& e) {
    std::cerr << "lowvis: " << e.what() << "\n";
    return kExitFailure;
  }
}
