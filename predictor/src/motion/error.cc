// Implementation of foresight/predictor/error.h.
#include "foresight/predictor/error.h"

#include <cstdio>
#include <cstdlib>

namespace foresight {

namespace {
std::string Place(const std::string& path, long line) {
  if (path.empty()) return "";
  return line > 0 ? path + ":" + std::to_string(line) + ": " : path + ": ";
}
}  // namespace

InputError::InputError(const std::filesystem::path& path, long line, const std::string& problem)
    : std::runtime_error(Place(path.string(), line) + problem),
      path_(path.string()),
      line_(line),
      problem_(problem) {}

InputError::InputError(const std::string& problem)
    : std::runtime_error(problem), problem_(problem) {}

namespace internal {

void ThrowInvalidArgument(const char* condition, const std::string& detail,
                          const std::source_location& where) {
  std::string message = std::string(where.function_name()) + ": condition '" + condition +
                        "' failed at " + where.file_name() + ":" + std::to_string(where.line());
  if (!detail.empty()) message += ": " + detail;
  throw std::invalid_argument(message);
}

void Abort(const char* condition, const std::source_location& where) {
  std::fprintf(stderr, "foresight: internal invariant '%s' failed in %s at %s:%u\n", condition,
               where.function_name(), where.file_name(), static_cast<unsigned>(where.line()));
  std::abort();
}

}  // namespace internal
}  // namespace foresight
