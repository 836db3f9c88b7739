// PLACEHOLDER: the owner replaces this file.
#include "commands.h"
namespace lowvis::cli {
void AddEvalMatchingCommand(CLI::App& /*eval*/, Action* /*action*/) {}
}  // namespace lowvis::cli
