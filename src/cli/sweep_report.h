// sweep.html of a sweep folder (`foresight sweep`, beside sweep.csv and sweep.md): the tables of
// sweep.md, the safety-productivity plot (sweep.png inlined), and one row per run linking to its
// own report.html, from the tables the sweep has just collected (nothing read back). Self-contained
// like report.html (sim/run_report.h): no network, the same style and the same load check for the
// browser test.
#pragma once

#include <filesystem>

#include "foresight/sim/sweep.h"

namespace foresight::cli {

/// Writes dir/sweep.html atomically from tables and dir/sweep.png (optional); returns its path.
std::filesystem::path WriteSweepReport(const std::filesystem::path& dir,
                                       const sim::SweepTables& tables);

}  // namespace foresight::cli
