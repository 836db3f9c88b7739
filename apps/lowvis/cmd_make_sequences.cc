// PLACEHOLDER: the owner replaces this file.
#include "commands.h"
namespace lowvis::cli {
void AddMakeSequencesCommand(CLI::App& /*app*/, Action* /*action*/) {}
}  // namespace lowvis::cli
