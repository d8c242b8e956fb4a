#pragma once

#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include "rltsc_agent/learner.h"
#include "rltsc_agent/replay_buffer.h"
#include "rltsc_agent/run_state.h"

namespace rltsc_agent {

/// A checkpoint folder: learner.pt (Learner::save), replay_<i>.bin per
/// training stream (ReplayBuffer::save) and trainer.state (the RunState).
///
/// trainer.state, version 3: magic "RLTSCTR3", then named numbers (a count,
/// then name, type tag, 8 bytes each, in any order), the last evaluation's
/// returns, the RNG as text, and the streams. Versions 1 (one stream, its
/// buffer in replay.bin) and 2 (fields by position) are still read, so
/// that runs checkpointed by earlier versions go on.
void write_run_state(std::ostream& out, const RunState& state);
/// Any version. `eval_every` fills the one field version 1 lacked. Throws
/// std::runtime_error naming `path` on a truncated, corrupt or foreign file.
RunState read_run_state(std::istream& in, const std::string& path, long eval_every, int* version = nullptr);

/// Writes the folder `dir` atomically: into dir.tmp, then swapped in, so
/// that a whole checkpoint exists at every moment.
void write_checkpoint(const std::string& dir, const Learner& learner,
                      const std::vector<const ReplayBuffer*>& buffers, const RunState& state);

/// Reads a checkpoint folder into `learner` and `buffers` (one per stream;
/// fresh objects the caller keeps only if this returns) and returns its
/// RunState. Throws std::runtime_error naming the file if anything is
/// missing, truncated or of another run's shape.
RunState read_checkpoint(const std::string& dir, Learner& learner, const std::vector<ReplayBuffer*>& buffers,
                         long eval_every);

}  // namespace rltsc_agent
