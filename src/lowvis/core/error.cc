#include "lowvis/core/error.h"

namespace lowvis::internal {

void ThrowInvalidArgument(const std::string& argument,
                          const std::string& expected,
                          const std::string& actual) {
  throw std::invalid_argument(argument + ": expected " + expected + ", got " + actual);
}

void ThrowInvariant(const char* condition, const char* file, int line) {
  throw std::logic_error(std::string("internal invariant failed: ") + condition + " at " + file +
                         ":" + std::to_string(line));
}

}  // namespace lowvis::internal
