// Errors, in three kinds (style.md 2.7):
//  - InputError: bad input (an archive file, a scenario, a model file, a flag). Its message starts
//    with the place: "S1/walking_1.txt:12: expected 99 values, found 98" (line 0 = whole file).
//  - FORESIGHT_THROW_UNLESS(cond): a broken caller contract; throws std::invalid_argument.
//  - FORESIGHT_DEMAND(cond): a broken internal invariant; prints and aborts.
#pragma once

#include <filesystem>
#include <source_location>
#include <stdexcept>
#include <string>

namespace foresight {

/// Bad input from a file or the user. what() is "<path>:<line>: <problem>" (":<line>" left out
/// when line is 0, i.e. the problem concerns the whole file).
class InputError : public std::runtime_error {
 public:
  InputError(const std::filesystem::path& path, long line, const std::string& problem);
  /// An error not tied to a file (a flag, an environment variable).
  explicit InputError(const std::string& problem);

  const std::string& path() const { return path_; }
  long line() const { return line_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string path_;
  long line_ = 0;
  std::string problem_;
};

namespace internal {
[[noreturn]] void ThrowInvalidArgument(const char* condition, const std::string& detail,
                                       const std::source_location& where);
[[noreturn]] void Abort(const char* condition, const std::source_location& where);
}  // namespace internal

}  // namespace foresight

/// Throws std::invalid_argument naming the condition, function, file and line unless cond holds.
/// An optional second argument (a std::string) adds detail.
#define FORESIGHT_THROW_UNLESS(cond, ...)                                           \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      ::foresight::internal::ThrowInvalidArgument(#cond, std::string{__VA_ARGS__},  \
                                                  std::source_location::current()); \
    }                                                                               \
  } while (false)

/// Aborts with the condition, function, file and line unless cond holds (always on).
#define FORESIGHT_DEMAND(cond)                                                         \
  do {                                                                                 \
    if (!(cond)) ::foresight::internal::Abort(#cond, std::source_location::current()); \
  } while (false)
