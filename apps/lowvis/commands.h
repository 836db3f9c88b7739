// The subcommand table of the lowvis CLI. Each Add*Command registers its
// options on `app` and, when selected, sets `action` to the work to run.
#pragma once

#include <functional>

#include <CLI/CLI.hpp>

namespace lowvis::cli {

// The work of the selected command; returns the exit code.
using Action = std::function<int()>;

void AddLinesCommand(CLI::App& app, Action* action);  // lowvis lines
void AddBenchCommand(CLI::App& app, Action* action);  // lowvis bench lines
void AddEvalCommand(CLI::App& app, Action* action);   // lowvis eval lines
void AddDemoCommand(CLI::App& app, Action* action);   // lowvis demo

}  // namespace lowvis::cli
