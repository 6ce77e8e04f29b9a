// Reading the Human3.6M exponential-map archive (evaluation.md section 1): one text file per
// subject/action/sub-sequence, one line per 50 Hz frame, 99 comma-separated decimals:
// root translation increment (3, mm), then 32 joint exp-maps (3 each, rad). Files are read from
// <root>/dataset/S<k>/<action>_<n>.txt or .txt.gz (zlib, transparently).
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace foresight {

inline constexpr int kArchiveValuesPerFrame = 99;
inline constexpr double kArchiveFps = 50.0;

/// Which recording: subject "S9", action "walking", subaction 1 or 2.
struct SequenceId {
  std::string subject;
  std::string action;
  int subaction = 1;

  std::string ToString() const;  ///< "S9/walking_1"
  bool operator==(const SequenceId&) const = default;
};

/// One recording as stored: values (99 x T), one column per frame, at fps.
struct Motion {
  SequenceId id;
  double fps = kArchiveFps;
  Eigen::MatrixXd values;  ///< (99 x T) archive values of each frame, as in the file

  int num_frames() const { return static_cast<int>(values.cols()); }
};

/// The 7 subjects, in order: S1, S5, S6, S7, S8, S9, S11.
const std::vector<std::string>& ArchiveSubjects();
/// The 15 actions, lower case, in alphabetical order.
const std::vector<std::string>& ArchiveActions();

/// The dataset root: flag if non-empty, else $H36M_DIR if set, else the default
/// (../shared/data/h3.6m beside the source tree). @throws InputError if the chosen folder has
/// no dataset/ subfolder, naming the folder and where the choice came from.
std::filesystem::path ResolveDataRoot(const std::string& flag = "");

/// <root>/dataset/<subject>/<action>_<n>.txt if present, else the .txt.gz, else nullopt.
std::optional<std::filesystem::path> FindSequenceFile(const std::filesystem::path& root,
                                                      const SequenceId& id);

/// Parses archive text into values (99 x T), one column per line. Every line, the last included,
/// must hold 99 comma-separated decimals and end with '\n' (or "\r\n"); the doubles are those of
/// strtod (correctly rounded). Anything else is an InputError naming path_for_errors, the 1-based
/// line and what was expected: a wrong value count ("expected 99 values, found 98"), a
/// non-number or an empty line, NaN/Inf or out of range ("value 7: expected a finite number,
/// found 'nan'"), an empty file (line 0), a last line without its newline (a truncated file).
/// Never a shortened result. About 800 MB/s of text on one core (bench/motion_io_bench.cc).
Eigen::MatrixXd ParseArchiveText(std::string_view text,
                                 const std::filesystem::path& path_for_errors);

/// Reads a .txt or .txt.gz file (decided by content: gzip magic bytes; several gzip members are
/// one file). A missing file, a truncated or corrupt gzip stream (including a CRC mismatch) or
/// data after the stream is an InputError naming the file; errors in the text name the file
/// (the .gz) and the line of the decompressed text.
Eigen::MatrixXd ReadArchiveFile(const std::filesystem::path& path);

/// Reads one recording from a dataset root. @throws InputError if it is missing or bad.
Motion ReadMotion(const std::filesystem::path& root, const SequenceId& id);

}  // namespace foresight
