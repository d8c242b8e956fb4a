#include "rltsc_sim/share_dir.h"

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace rltsc_sim {

namespace fs = std::filesystem;

std::string find_share_dir(const std::string& package, const std::string& folder, const char* env_var) {
  const fs::path relative = fs::path("share") / package / folder;
  std::vector<fs::path> searched;
  auto found = [&](const fs::path& candidate) {
    searched.push_back(candidate);
    std::error_code error;
    return fs::is_directory(candidate, error);
  };
  if (const char* own = std::getenv(env_var); own && *own) {
    if (found(own)) return own;
    throw std::runtime_error(std::string("$") + env_var + " is '" + own + "', which is not a folder");
  }
  std::error_code error;
  const fs::path exe_dir = fs::read_symlink("/proc/self/exe", error).parent_path();
  if (!error) {
    for (const fs::path& base : {exe_dir / ".." / "..", exe_dir / "..", exe_dir}) {
      if (found(base / relative)) return fs::weakly_canonical(base / relative).string();
    }
  }
  if (const char* prefixes = std::getenv("CMAKE_PREFIX_PATH")) {
    std::istringstream list(prefixes);
    for (std::string prefix; std::getline(list, prefix, ':');) {
      if (!prefix.empty() && found(fs::path(prefix) / relative))
        return (fs::path(prefix) / relative).string();
    }
  }
  std::string places;
  for (const fs::path& place : searched) places += "\n  " + place.lexically_normal().string();
  throw std::runtime_error(
      "cannot find " + relative.string() + " (set $" + env_var +
      " to the folder, or source the setup.bash of a workspace that has it); searched:" + places);
}

}  // namespace rltsc_sim
