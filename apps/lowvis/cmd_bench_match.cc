// PLACEHOLDER: the owner replaces this file.
#include "commands.h"
namespace lowvis::cli {
void AddBenchMatchCommand(CLI::App& /*bench*/, Action* /*action*/) {}
}  // namespace lowvis::cli
