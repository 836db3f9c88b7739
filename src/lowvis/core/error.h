// Error types and argument checks shared by every layer (docs/conventions.md).
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace lowvis {

// A file that is missing, unreadable or corrupt. The message names the path.
class IoError : public std::runtime_error {
 public:
  IoError(const std::string& path, const std::string& what)
      : std::runtime_error(path + ": " + what), path_(path) {}
  // The path that failed.
  [[nodiscard]] const std::string& path() const { return path_; }

 private:
  std::string path_;
};

namespace internal {
template <typename T>
std::string ToText(const T& value) {
  std::ostringstream os;
  os << value;
  return os.str();
}
[[noreturn]] void ThrowInvalidArgument(const std::string& argument,
                                       const std::string& expected,
                                       const std::string& actual);
[[noreturn]] void ThrowInvariant(const char* condition, const char* file, int line);
}  // namespace internal

// Throws std::invalid_argument("ARG: expected EXPECTED, got ACTUAL").
template <typename T>
[[noreturn]] void ThrowBadArgument(const std::string& argument,
                                   const std::string& expected,
                                   const T& actual) {
  internal::ThrowInvalidArgument(argument, expected, internal::ToText(actual));
}

}  // namespace lowvis

// Throws std::invalid_argument naming the argument, the expectation and the value
// when `cond` is false. `actual` is streamed with operator<<.
#define LOWVIS_CHECK_ARG(cond, argument, expected, actual)    \
  do {                                                        \
    if (!(cond)) ::lowvis::ThrowBadArgument((argument), (expected), (actual)); \
  } while (false)

// Debug-only invariant: throws std::logic_error in debug builds, no code in release.
#ifdef NDEBUG
#define LOWVIS_DCHECK(cond) \
  do {                      \
  } while (false)
#else
#define LOWVIS_DCHECK(cond) \
  do {                      \
    if (!(cond)) ::lowvis::internal::ThrowInvariant(#cond, __FILE__, __LINE__); \
  } while (false)
#endif
