// FindShareDir (share_dir.h).
#include "foresight/sim/share_dir.h"

#include <cstdlib>
#include <mutex>
#include <string_view>
#include <system_error>

namespace foresight::sim {

namespace {

std::mutex g_installed_mutex;
std::filesystem::path g_installed;  // SetInstalledShareDir's; empty if not set

}  // namespace

void SetInstalledShareDir(const std::filesystem::path& dir) {
  const std::lock_guard<std::mutex> lock(g_installed_mutex);
  g_installed = dir;
}

std::filesystem::path FindShareDir(const std::string& name) {
  // FORESIGHT_SOURCE_DIR and FORESIGHT_SHARE_FROM_BIN ("../share/foresight") come from
  // src/CMakeLists.txt.
  const std::filesystem::path source = std::filesystem::path(FORESIGHT_SOURCE_DIR) / name;
  std::error_code ec;
  const char* ignore = std::getenv("FORESIGHT_IGNORE_SOURCE_TREE");
  if ((ignore == nullptr || std::string_view(ignore) != "1") &&
      std::filesystem::is_directory(source, ec)) {
    return source;
  }
  {
    const std::lock_guard<std::mutex> lock(g_installed_mutex);
    if (!g_installed.empty() && std::filesystem::is_directory(g_installed / name, ec)) {
      return g_installed / name;
    }
  }
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const std::filesystem::path installed =
        (exe.parent_path() / FORESIGHT_SHARE_FROM_BIN / name).lexically_normal();
    if (std::filesystem::is_directory(installed, ec)) return installed;
  }
  return source;
}

}  // namespace foresight::sim
