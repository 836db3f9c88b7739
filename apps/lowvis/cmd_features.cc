// PLACEHOLDER: the owner replaces this file.
#include "commands.h"
namespace lowvis::cli {
void AddFeaturesCommand(CLI::App& /*app*/, Action* /*action*/) {}
void AddBenchFeaturesCommand(CLI::App& /*bench*/, Action* /*action*/) {}
}  // namespace lowvis::cli
