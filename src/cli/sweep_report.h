// sweep.html of a sweep folder (`foresight sweep`, beside sweep.csv and sweep.md): the tables of
// sweep.md, the safety-productivity plot (sweep.png inlined), and one row per run linking to its
// own report.html. Self-contained like report.html (run_report.h): no network, the same style
// and the same load check for the browser test.
#pragma once

#include <filesystem>

namespace foresight::cli {

/// Writes dir/sweep.html atomically from dir/sweep.md and dir/sweep.csv (required) and
/// dir/sweep.png (optional); returns its path.
/// @throws InputError naming the file if sweep.md or sweep.csv is missing
std::filesystem::path WriteSweepReport(const std::filesystem::path& dir);

}  // namespace foresight::cli
