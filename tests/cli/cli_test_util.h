// Helpers for the gtests that drive the built foresight executable (tests/cli/*_test.cc).
#pragma once

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "common/test_util.h"

namespace foresight::testing {

/// The exit code of one foresight command and its stdout and stderr together.
struct ProgramResult {
  int exit_code = -1;  ///< -1 if it did not exit normally
  std::string output;
};

/// Runs a shell command with its stdout and stderr in log_file.
inline ProgramResult RunShell(const std::string& command, const std::filesystem::path& log_file) {
  std::string line = command;
  line += " >'";
  line += log_file.string();
  line += "' 2>&1";
  const int status = std::system(line.c_str());
  ProgramResult result;
  if (status != -1 && WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  std::ifstream in(log_file, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  result.output = ss.str();
  return result;
}

/// Runs `foresight ARGS` (ARGS as a shell would split them) with its output in log_file.
inline ProgramResult RunForesight(const std::string& args, const std::filesystem::path& log_file) {
  // Appended piece by piece (GCC 12's -Wrestrict misfires on "'" + std::string&&).
  std::string command = "'";
  command += (BinaryDir() / "foresight").string();
  command += "' ";
  command += args;
  return RunShell(command, log_file);
}

/// A whole file's bytes ("" if it cannot be read).
inline std::string ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The source tree (tests/testdata/../..).
inline std::filesystem::path SourceDir() { return TestDataDir().parent_path().parent_path(); }

/// 'path', for a shell command line (appended piece by piece: GCC 12's -Wrestrict misfires on
/// "'" + std::string&&).
inline std::string Quote(const std::filesystem::path& p) {
  std::string q = "'";
  q += p.string();
  q += "'";
  return q;
}

/// The quoted smoke scenario of the source tree.
inline std::string SmokeScenario() { return Quote(SourceDir() / "scenarios/smoke.yaml"); }

/// " --data 'ROOT'" for the archive the tests use.
inline std::string DataFlag() { return " --data " + Quote(DataRoot()); }

}  // namespace foresight::testing
