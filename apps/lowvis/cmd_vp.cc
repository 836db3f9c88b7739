// PLACEHOLDER: the owner replaces this file.
#include "commands.h"
namespace lowvis::cli {
void AddVpCommand(CLI::App& /*app*/, Action* /*action*/) {}
void AddEvalVpCommand(CLI::App& /*eval*/, Action* /*action*/) {}
}  // namespace lowvis::cli
