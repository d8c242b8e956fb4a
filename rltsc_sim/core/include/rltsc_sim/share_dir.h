#pragma once

#include <string>

namespace rltsc_sim {

/// A package's data folder share/<package>/<folder>, found at run time the
/// way catkin lays packages out, so that one binary works from a devel
/// space, an install space or a plain CMake build alike:
///   1. $<env_var>, if set (a folder of the user's own);
///   2. beside the running executable: <exe dir>/../../share/... (catkin's
///      lib/<package>/ layout), <exe dir>/../share/..., <exe dir>/share/...
///      (a plain CMake build, whose CMakeLists links share/ there);
///   3. <prefix>/share/... for every prefix of $CMAKE_PREFIX_PATH (what a
///      devel or install space's setup.bash sets; isolated builds).
/// std::runtime_error naming every place searched if none holds it.
std::string find_share_dir(const std::string& package, const std::string& folder, const char* env_var);

}  // namespace rltsc_sim
