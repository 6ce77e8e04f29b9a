// Implementation of foresight/predictor/file_util.h.
#include "foresight/predictor/file_util.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>

#include "foresight/predictor/error.h"

namespace foresight {

std::filesystem::path AtomicTemporaryPath(const std::filesystem::path& path) {
  return path.string() + ".tmp." + std::to_string(static_cast<long>(::getpid()));
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content) {
  std::error_code ec;
  if (path.has_parent_path()) {
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) throw InputError(path, 0, "cannot create directory: " + ec.message());
  }
  const std::filesystem::path tmp = AtomicTemporaryPath(path);
  {
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (f == nullptr)
      throw InputError(tmp, 0, std::string("cannot open for writing: ") + std::strerror(errno));
    const size_t written = std::fwrite(content.data(), 1, content.size(), f);
    const bool ok = written == content.size() && std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
    const int saved_errno = errno;
    std::fclose(f);
    if (!ok) {
      std::filesystem::remove(tmp, ec);
      throw InputError(path, 0, std::string("write failed: ") + std::strerror(saved_errno));
    }
  }
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw InputError(path, 0, "cannot rename temporary file into place: " + ec.message());
  }
}

std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw InputError(path, 0, "read failed");
  return ss.str();
}

}  // namespace foresight
