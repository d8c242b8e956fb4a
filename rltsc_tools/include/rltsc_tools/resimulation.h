#pragma once

#include <map>
#include <string>

// Re-simulation of recorded episodes (rltsc_resim; the bag fuzzer runs it
// on every episode it reads).

#include <cstddef>
#include <optional>
#include <string>

#include "rltsc_tools/recording.h"

namespace rltsc_tools {

struct Verdict {
  std::size_t steps = 0, frames_compared = 0;
  double recorded_return = 0;
  bool complete = false;  ///< the recording holds the episode's last step
  std::optional<std::string> first_difference;
};

/// Replays `episode` (which has a start) in a fresh environment from its
/// recorded state and compares rewards, discounts, end markers and, where
/// recorded, camera frames step by step. Throws what the environment
/// throws for a start it cannot load or restore.
/// `task_files`: task name -> task file, for episodes of tasks loaded from
/// a file (the bag records the task's name); a registered name needs none.
Verdict resimulate(const RecordedEpisode& episode, const Recording& recording,
                   const std::map<std::string, std::string>& task_files = {});

}  // namespace rltsc_tools
