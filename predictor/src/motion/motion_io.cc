// Implementation of foresight/predictor/motion_io.h.
//
// The parser is hand-rolled for speed (about one number per 10 bytes of text): a decimal with at
// most 19 digits, no exponent, at most 22 of them after the point and a mantissa below 2^53 is
// mantissa / 10^k, one correctly rounded IEEE division of two exact doubles (Clinger's fast
// path), hence the same double as strtod. Anything else (exponents, long mantissas, nan, inf)
// goes to std::from_chars, which is correctly rounded too.
#include "foresight/predictor/motion_io.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <system_error>

#include "foresight/predictor/error.h"

namespace foresight {

namespace {

constexpr std::array<double, 23> kPow10 = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                           1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                           1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

inline bool IsDigit(char c) { return static_cast<unsigned char>(c - '0') < 10; }

// A short, printable excerpt of the token at p (up to the next comma or line end).
std::string Token(const char* p, const char* end) {
  const char* q = p;
  while (q < end && *q != ',' && *q != '\r' && q - p < 24) ++q;
  std::string t(p, q);
  for (char& c : t) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) >= 0x7f) c = '?';
  }
  if (q < end && *q != ',' && *q != '\r') t += "...";
  return t;
}

int CountValues(const char* begin, const char* end) {
  return 1 + static_cast<int>(std::count(begin, end, ','));
}

enum class NumberStatus { kOk, kNotANumber, kNotFinite, kOutOfRange };

// Parses one number starting at p (not past end); on success advances p past it.
inline NumberStatus ParseNumber(const char*& p, const char* end, double* value) {
  const char* q = p;
  bool negative = false;
  if (q < end && (*q == '-' || *q == '+')) {
    negative = *q == '-';
    ++q;
  }
  uint64_t mantissa = 0;
  int digits = 0;
  int fraction_digits = 0;
  while (q < end && IsDigit(*q)) {
    mantissa = mantissa * 10 + static_cast<uint64_t>(*q - '0');
    ++digits;
    ++q;
  }
  if (q < end && *q == '.') {
    ++q;
    while (q < end && IsDigit(*q)) {
      mantissa = mantissa * 10 + static_cast<uint64_t>(*q - '0');
      ++digits;
      ++fraction_digits;
      ++q;
    }
  }
  const bool exponent_follows = q < end && (*q == 'e' || *q == 'E');
  if (digits > 0 && digits <= 19 && fraction_digits <= 22 && !exponent_follows &&
      mantissa <= (uint64_t{1} << 53)) {
    const double v = static_cast<double>(mantissa) / kPow10[fraction_digits];
    *value = negative ? -v : v;
    p = q;
    return NumberStatus::kOk;
  }
  // Slow path. from_chars takes no leading '+', so it is skipped, but then a '-' after it would
  // read "+-5" as -5, which strtod rejects.
  const char* start = (p < end && *p == '+') ? p + 1 : p;
  if (start != p && start < end && *start == '-') return NumberStatus::kNotANumber;
  double v = 0.0;
  const auto [ptr, ec] = std::from_chars(start, end, v, std::chars_format::general);
  if (ec == std::errc::result_out_of_range) return NumberStatus::kOutOfRange;
  if (ec != std::errc() || ptr == start) return NumberStatus::kNotANumber;
  if (!std::isfinite(v)) return NumberStatus::kNotFinite;
  *value = v;
  p = ptr;
  return NumberStatus::kOk;
}

// The error for value k (0-based) of a line that is not a finite number followed by a comma.
[[noreturn]] __attribute__((noinline, cold)) void ThrowValueError(const std::filesystem::path& path,
                                                                  long line, int k,
                                                                  NumberStatus status,
                                                                  const char* value_begin,
                                                                  const char* end) {
  std::string problem = "value ";
  problem += std::to_string(k + 1);
  switch (status) {
    case NumberStatus::kNotFinite:
      problem += ": expected a finite number, found '";
      break;
    case NumberStatus::kOutOfRange:
      problem += ": expected a number in the range of a double, found '";
      break;
    default:
      problem += ": expected a number, found '";
      break;
  }
  problem += Token(value_begin, end);
  problem += '\'';
  throw InputError(path, line, problem);
}

// Reads a whole file into bytes. Missing and unreadable files name the path.
std::string ReadBytes(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) throw InputError(path, 0, "no such file");
  if (std::filesystem::is_directory(path, ec)) {
    throw InputError(path, 0, "is a folder, expected an archive file");
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    throw InputError(path, 0, std::string("cannot open for reading: ") + std::strerror(errno));
  }
  std::string bytes;
  const auto size = std::filesystem::file_size(path, ec);
  if (!ec) bytes.resize(size);
  size_t n = std::fread(bytes.data(), 1, bytes.size(), f);
  bytes.resize(n);
  // Files that grow while read (or report no size) are read to their end.
  char buffer[1 << 16];
  while ((n = std::fread(buffer, 1, sizeof buffer, f)) > 0) bytes.append(buffer, n);
  const bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw InputError(path, 0, "read failed");
  return bytes;
}

bool HasGzipMagic(std::string_view bytes) {
  return bytes.size() >= 2 && static_cast<unsigned char>(bytes[0]) == 0x1f &&
         static_cast<unsigned char>(bytes[1]) == 0x8b;
}

// Inflates a gzip file (one or more members). Truncated or corrupt streams are InputErrors.
std::string Gunzip(std::string_view bytes, const std::filesystem::path& path) {
  std::string out;
  // The gzip trailer's ISIZE (uncompressed size mod 2^32) of the last member: a good first guess,
  // bounded so that a corrupt trailer cannot ask for gigabytes.
  size_t guess = 4 * bytes.size() + 4096;
  if (bytes.size() >= 18) {
    const auto* t = reinterpret_cast<const unsigned char*>(bytes.data() + bytes.size() - 4);
    const size_t isize = size_t{t[0]} | size_t{t[1]} << 8 | size_t{t[2]} << 16 | size_t{t[3]} << 24;
    if (isize <= 64 * bytes.size() + (1 << 20)) guess = isize + 1;
  }
  out.resize(guess);

  z_stream zs;
  std::memset(&zs, 0, sizeof zs);
  if (inflateInit2(&zs, 16 + MAX_WBITS) != Z_OK) {
    throw InputError(path, 0, "zlib could not be initialised");
  }
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data()));
  zs.avail_in = static_cast<uInt>(bytes.size());
  size_t produced = 0;
  int status = Z_OK;
  while (true) {
    if (produced == out.size()) out.resize(2 * out.size());
    zs.next_out = reinterpret_cast<Bytef*>(out.data() + produced);
    zs.avail_out = static_cast<uInt>(std::min<size_t>(out.size() - produced, 1u << 30));
    const uInt before = zs.avail_out;
    status = inflate(&zs, Z_NO_FLUSH);
    produced += before - zs.avail_out;
    if (status == Z_STREAM_END) {
      if (zs.avail_in == 0) break;
      // Another gzip member may follow (as `cat a.gz b.gz` makes); anything else is an error.
      const std::string_view rest(reinterpret_cast<const char*>(zs.next_in), zs.avail_in);
      if (!HasGzipMagic(rest)) {
        inflateEnd(&zs);
        throw InputError(path, 0, "unexpected data after the end of the gzip stream");
      }
      inflateReset(&zs);
      continue;
    }
    if (status == Z_OK) continue;
    if (status == Z_BUF_ERROR && zs.avail_in == 0) {
      inflateEnd(&zs);
      throw InputError(path, 0,
                       "truncated gzip file: the compressed data ends before the end of the "
                       "stream (after " +
                           std::to_string(produced) + " decompressed bytes)");
    }
    if (status == Z_BUF_ERROR) continue;  // output full: grow and go on
    const std::string message = zs.msg != nullptr ? zs.msg : "zlib error " + std::to_string(status);
    inflateEnd(&zs);
    throw InputError(path, 0, "corrupt gzip data: " + message);
  }
  inflateEnd(&zs);
  out.resize(produced);
  return out;
}

}  // namespace

std::string SequenceId::ToString() const {
  return subject + "/" + action + "_" + std::to_string(subaction);
}

const std::vector<std::string>& ArchiveSubjects() {
  static const std::vector<std::string> subjects = {"S1", "S5", "S6", "S7", "S8", "S9", "S11"};
  return subjects;
}

const std::vector<std::string>& ArchiveActions() {
  static const std::vector<std::string> actions = {
      "directions",  "discussion", "eating",  "greeting",    "phoning",
      "posing",      "purchases",  "sitting", "sittingdown", "smoking",
      "takingphoto", "waiting",    "walking", "walkingdog",  "walkingtogether"};
  return actions;
}

std::filesystem::path ResolveDataRoot(const std::string& flag) {
  std::filesystem::path root;
  std::string source;
  if (!flag.empty()) {
    root = flag;
    source = "--data";
  } else if (const char* env = std::getenv("H36M_DIR"); env != nullptr && *env != '\0') {
    root = env;
    source = "$H36M_DIR";
  } else {
    root = std::filesystem::path(FORESIGHT_DEFAULT_DATA_DIR).lexically_normal();
    source = "the default";
  }
  std::error_code ec;
  if (!std::filesystem::is_directory(root, ec)) {
    throw InputError(root, 0, "no such folder (data root from " + source + ")");
  }
  if (!std::filesystem::is_directory(root / "dataset", ec)) {
    throw InputError(root, 0,
                     "no dataset/ folder here (data root from " + source +
                         "; expected <root>/dataset/S<k>/<action>_<n>.txt[.gz])");
  }
  return root;
}

std::optional<std::filesystem::path> FindSequenceFile(const std::filesystem::path& root,
                                                      const SequenceId& id) {
  const std::filesystem::path base =
      root / "dataset" / id.subject / (id.action + "_" + std::to_string(id.subaction) + ".txt");
  std::error_code ec;
  if (std::filesystem::is_regular_file(base, ec)) return base;
  std::filesystem::path gz = base;
  gz += ".gz";
  if (std::filesystem::is_regular_file(gz, ec)) return gz;
  return std::nullopt;
}

Eigen::MatrixXd ParseArchiveText(std::string_view text,
                                 const std::filesystem::path& path_for_errors) {
  constexpr int kValues = kArchiveValuesPerFrame;
  if (text.empty()) {
    throw InputError(path_for_errors, 0, "empty file: expected lines of 99 comma-separated values");
  }
  const char* const text_end = text.data() + text.size();
  const bool ends_with_newline = text.back() == '\n';
  const long num_lines =
      static_cast<long>(std::count(text.begin(), text.end(), '\n')) + (ends_with_newline ? 0 : 1);
  // A good line has at least 99 digits, 98 commas and a newline. So if lines 1..k are good,
  // k <= size / 198: a file of mostly short lines (or only newlines) is reported at its first bad
  // line without first allocating 792 bytes per line.
  constexpr size_t kMinLineBytes = 2 * kValues;
  const long capacity =
      std::min<long>(num_lines, static_cast<long>(text.size() / kMinLineBytes) + 1);
  Eigen::MatrixXd values(kValues, capacity);
  double* out = values.data();

  const char* p = text.data();
  for (long line = 1; line <= num_lines; ++line, out += kValues) {
    FORESIGHT_DEMAND(line <= capacity);
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', text_end - p));
    if (eol == nullptr) eol = text_end;
    const char* end = (eol > p && eol[-1] == '\r') ? eol - 1 : eol;  // tolerate CRLF
    const char* const line_begin = p;
    if (p == end) {
      throw InputError(path_for_errors, line,
                       "expected 99 comma-separated values, found an empty line");
    }
    for (int k = 0; k < kValues; ++k) {
      if (p == end) {
        throw InputError(
            path_for_errors, line,
            "expected 99 values, found " + std::to_string(k) +
                (eol == text_end ? " (the file ends inside this line: truncated?)" : ""));
      }
      const char* const value_begin = p;
      const NumberStatus status = ParseNumber(p, end, out + k);
      // A number must be followed by a comma (or, after the last one, the line end).
      const bool separated = p == end || *p == ',';
      if (status != NumberStatus::kOk || !separated) {
        ThrowValueError(path_for_errors, line, k, status, value_begin, end);
      }
      if (k + 1 < kValues) {
        if (p < end) ++p;  // the comma
      } else if (p != end) {
        throw InputError(
            path_for_errors, line,
            "expected 99 values, found " + std::to_string(CountValues(line_begin, end)));
      }
    }
    if (eol == text_end) {
      // 99 good values but no line end: the file was cut here, maybe inside the last number.
      throw InputError(path_for_errors, line,
                       "the last line has no line end (truncated file?); every line, the last "
                       "included, must end with a newline");
    }
    p = eol + 1;
  }
  FORESIGHT_DEMAND(capacity == num_lines);  // every line was good, so all fitted
  return values;
}

Eigen::MatrixXd ReadArchiveFile(const std::filesystem::path& path) {
  std::string bytes = ReadBytes(path);
  if (HasGzipMagic(bytes)) bytes = Gunzip(bytes, path);
  return ParseArchiveText(bytes, path);
}

Motion ReadMotion(const std::filesystem::path& root, const SequenceId& id) {
  std::error_code ec;
  if (!std::filesystem::is_directory(root / "dataset", ec)) {
    throw InputError(root, 0, "no dataset/ folder here (expected <root>/dataset/S<k>/...)");
  }
  const std::filesystem::path folder = root / "dataset" / id.subject;
  if (!std::filesystem::is_directory(folder, ec)) {
    throw InputError(folder, 0, "no such folder (subject " + id.subject + ")");
  }
  const auto file = FindSequenceFile(root, id);
  if (!file) {
    const std::string stem = id.action + "_" + std::to_string(id.subaction);
    throw InputError(folder / (stem + ".txt"), 0,
                     "missing: neither " + stem + ".txt nor " + stem + ".txt.gz exists");
  }
  Motion motion;
  motion.id = id;
  motion.fps = kArchiveFps;
  motion.values = ReadArchiveFile(*file);
  return motion;
}

}  // namespace foresight
