// Helpers shared by the harnesses (header-only: each harness is one executable).
#pragma once

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace foresight::fuzz {

/// A folder of this process under $TMPDIR, removed at exit: the readers under test take paths.
/// (Left behind when a crash ends the process; scripts/fuzz.sh points TMPDIR at its scratch.)
inline const std::filesystem::path& ScratchFolder() {
  struct Folder {
    std::filesystem::path path;
    Folder() {
      path =
          std::filesystem::temp_directory_path() / ("foresight_fuzz_" + std::to_string(::getpid()));
      std::filesystem::create_directories(path);
    }
    ~Folder() {
      std::error_code ec;
      std::filesystem::remove_all(path, ec);
    }
  };
  static const Folder folder;
  return folder.path;
}

/// Writes bytes to ScratchFolder()/name (replacing it) and returns its path.
inline std::filesystem::path WriteScratchFile(const std::string& name, const void* data,
                                              std::size_t size) {
  const std::filesystem::path path = ScratchFolder() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();  // the harness's own failure, not the reader's
  }
  return path;
}

/// Ends the process on a broken promise of the code under test (the harness's own checks).
[[noreturn]] inline void Fail(const std::string& what) {
  std::fprintf(stderr, "fuzz: %s\n", what.c_str());
  std::abort();
}

}  // namespace foresight::fuzz
