// The trained-model file: one self-describing file holding the GP configuration, every group's
// parameters, and whatever the data pipeline needs to use them (normalisation statistics, the
// pruned-dimension map, the training-data fingerprint) as named strings and double arrays.
//
// Layout (format version 1): a text header, then raw little-endian float64 blocks, then a CRC-32
// of everything before it:
//   FORESIGHT-GP-MODEL\n
//   version 1\n
//   config <key> <value>\n               ... every GpConfig field
//   meta <key> <n>\n<n bytes>\n           ... free-form strings
//   array <name> <n>\n<8n bytes>\n        ... named double arrays
//   params <groups> <doubles per group>\n<8 * groups * size bytes>\n
//   crc32 <8 hex digits>\n
// Loading checks the magic line, the version, every size (against GpLayout of the stored
// config) and the checksum, and names what is wrong. Files are written atomically.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "foresight/predictor/gp.h"

namespace foresight {

inline constexpr int kGpModelFormatVersion = 1;

/// A trained model and its side information.
struct GpModelFile {
  GpParameters params{GpConfig{}, 0};
  std::map<std::string, std::string> meta;            ///< e.g. "representation" -> "6d"
  std::map<std::string, std::vector<double>> arrays;  ///< e.g. "norm_mean" -> (G)
};

/// The file's bytes (what WriteGpModelFile writes).
std::string SerializeGpModel(const GpModelFile& model);
/// Parses bytes produced by SerializeGpModel. @throws InputError(path, 0, problem) naming the
/// problem: "not a Foresight GP model file", "format version 7, expected 1", "checksum
/// mismatch", "truncated ...", "params: 2463 doubles per group, the config needs 2466".
GpModelFile ParseGpModel(const std::string& bytes, const std::filesystem::path& path);

/// Writes atomically (WriteFileAtomically). @throws InputError if the file cannot be written.
void WriteGpModelFile(const std::filesystem::path& path, const GpModelFile& model);
/// @throws InputError naming the path and the problem.
GpModelFile ReadGpModelFile(const std::filesystem::path& path);

}  // namespace foresight
