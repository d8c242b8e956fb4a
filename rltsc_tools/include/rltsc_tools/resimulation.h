#pragma once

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
Verdict resimulate(const RecordedEpisode& episode, const Recording& recording);

}  // namespace rltsc_tools
