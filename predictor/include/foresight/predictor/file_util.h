// Small file helpers shared by every writer: outputs are written atomically (temp file in the
// same directory, then rename), so a reader never sees a half-written file.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace foresight {

/// Writes content to path atomically: <path>.tmp.<pid> is written, flushed and renamed over path.
/// Creates missing parent directories. @throws InputError naming the path if anything fails.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

/// Reads a whole file into a string. @throws InputError naming the path if it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

}  // namespace foresight
