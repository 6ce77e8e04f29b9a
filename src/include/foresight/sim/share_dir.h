// Where Foresight's shipped files are (the trained models, the plot scripts, the scenarios): in
// the source tree the build came from, else in the install prefix of the running program or of
// the Python module.
#pragma once

#include <filesystem>
#include <string>

namespace foresight::sim {

/// The folder `name` ("models", "scripts", "scenarios") of the shipped files:
///   1. <source tree>/<name>, if it exists (the build tree; unless $FORESIGHT_IGNORE_SOURCE_TREE
///      is 1, which the install test sets to check the next rules);
///   2. <SetInstalledShareDir's folder>/<name>, if one was set and it exists (the installed
///      Python module);
///   3. <dir of the running executable>/../share/foresight/<name>, if it exists (an installed
///      tree: `cmake --install build --prefix P` puts the program in P/bin, the files in
///      P/share/foresight);
///   4. else <source tree>/<name> all the same, so that messages name where it was expected.
std::filesystem::path FindShareDir(const std::string& name);

/// Rule 2 of FindShareDir, for code that does not run as the installed program: the Python
/// module runs inside python3, whose executable says nothing about our prefix, so it sets
/// P/share/foresight from its own place in P when it is imported. Thread-safe.
void SetInstalledShareDir(const std::filesystem::path& dir);

}  // namespace foresight::sim
