// Implementation of foresight/predictor/motion_io.h (placeholder: ResolveDataRoot only).
#include "foresight/predictor/motion_io.h"

#include <cstdlib>

#include "foresight/predictor/error.h"

namespace foresight {

std::filesystem::path ResolveDataRoot(const std::string& flag) {
  std::filesystem::path root;
  std::string source;
  if (!flag.empty()) {
    root = flag;
    source = "--data";
  } else if (const char* env = std::getenv("H36M_DIR"); env != nullptr && *env != '\0') {
    root = env;
    source = "$H36M_DIR";
  } else {
    root = FORESIGHT_DEFAULT_DATA_DIR;
    source = "the default";
  }
  if (!std::filesystem::is_directory(root / "dataset")) {
    throw InputError(root, 0, "no dataset/ folder here (data root from " + source + ")");
  }
  return root;
}

}  // namespace foresight
