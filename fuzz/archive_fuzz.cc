// Fuzz harness for the archive reader (motion_io.h): ParseArchiveText on the input, then
// ReadArchiveFile on it as a file (the .txt / .txt.gz reader: gzip by content, several members).
// InputError is the documented answer to bad input and is caught; anything else escaping, a
// sanitizer report or an abort is a defect. Accepted text is also checked against the header's
// promise that every value is the double strtod reads.
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <string_view>

#include "foresight/predictor/error.h"
#include "foresight/predictor/motion_io.h"
#include "fuzz_util.h"

namespace {

void CheckAgainstStrtod(std::string_view text, const Eigen::MatrixXd& values) {
  Eigen::Index line = 0;
  for (std::size_t pos = 0; pos < text.size(); ++line) {
    // Accepted text ends every line with '\n' (or "\r\n").
    const std::size_t eol = text.find('\n', pos);
    std::string_view row = text.substr(pos, eol - pos);
    if (!row.empty() && row.back() == '\r') row.remove_suffix(1);
    if (line >= values.cols()) foresight::fuzz::Fail("more lines than columns");
    int k = 0;
    for (std::size_t start = 0;; ++k) {
      const std::size_t comma = row.find(',', start);
      const std::string token(row.substr(start, comma == row.npos ? row.npos : comma - start));
      char* end = nullptr;
      const double expected = std::strtod(token.c_str(), &end);
      const double parsed = k < values.rows() ? values(k, line) : 0.0;
      // Bitwise, so that -0 and 0 differ.
      if (k >= values.rows() || end != token.c_str() + token.size() ||
          std::memcmp(&expected, &parsed, sizeof parsed) != 0) {
        foresight::fuzz::Fail("line " + std::to_string(line + 1) + " value " +
                              std::to_string(k + 1) + " '" + token + "' was accepted as " +
                              std::to_string(parsed) + "; strtod reads it differently or not");
      }
      if (comma == row.npos) break;
      start = comma + 1;
    }
    if (k + 1 != values.rows()) foresight::fuzz::Fail("a line of the wrong length was accepted");
    pos = eol + 1;
  }
  if (line != values.cols()) foresight::fuzz::Fail("fewer lines than columns");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    CheckAgainstStrtod(text, foresight::ParseArchiveText(text, "input.txt"));
  } catch (const foresight::InputError&) {
  }
  try {
    foresight::ReadArchiveFile(foresight::fuzz::WriteScratchFile("input.txt", data, size));
  } catch (const foresight::InputError&) {
  }
  return 0;
}
