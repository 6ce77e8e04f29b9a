// Small file helpers shared by every writer: outputs are written atomically (temp file in the
// same directory, then rename), so a reader never sees a half-written file.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace foresight {

/// <path>.tmp.<pid>: where WriteFileAtomically writes before the rename (so that a process
/// interrupted by a signal can remove it).
std::filesystem::path AtomicTemporaryPath(const std::filesystem::path& path);

/// Writes content to path atomically: <path>.tmp.<pid> is written, flushed and renamed over path.
/// Creates missing parent directories. @throws InputError naming the path if anything fails.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

/// Reads a whole file into a string. @throws InputError naming the path if it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

}  // namespace foresight
