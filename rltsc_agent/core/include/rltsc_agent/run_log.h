#pragma once

#include <cstdint>
#include <fstream>
#include <string>

#include "rltsc_agent/evaluation.h"
#include "rltsc_agent/learner.h"

namespace rltsc_agent {

/// Where a run stands, for progress lines and the agent node's topic.
struct TrainerProgress {
  std::string mode, task;
  long env_steps = 0, env_steps_total = 0, agent_steps = 0, updates = 0;
  long lost_steps = 0;  ///< agent steps whose Step call failed: not stored (RunState::lost_steps)
  int episodes = 0;
  double last_return = 0;
  double updates_per_second = 0;
  long replay_size = 0, replay_capacity = 0;  ///< transitions stored / room for, over all streams
  double elapsed_s = 0, eta_s = 0;            ///< eta_s -1: unknown (before the first update)
  EvalResult last_eval;
  long last_eval_env_steps = 0;
  UpdateMetrics metrics;
};

/// Time left at the rate of this session: `elapsed` seconds for the steps
/// from `session_start_steps` to `steps`, `total - steps` still to go
/// (a resumed run's earlier steps took their time in another process);
/// -1 (unknown) before this session has a step to measure.
double estimate_remaining_seconds(double elapsed, long session_start_steps, long steps, long total);

/// "[mode task] env 4000/100000 (4%) | episode ... ETA 0:09:17"
std::string progress_line(const TrainerProgress& progress);

/// A run's CSV logs in its output folder: train.csv, a row per training
/// episode; eval.csv, a row per evaluation. Rows are flushed as written.
class RunLog {
 public:
  /// Fresh logs (headers only).
  static RunLog start(const std::string& dir);
  /// The logs of a resumed run, cut back to the sizes its checkpoint
  /// recorded (rows a stopped run wrote after it go), then appended to.
  static RunLog resume(const std::string& dir, std::uint64_t train_bytes, std::uint64_t eval_bytes,
                       std::uint64_t levels_bytes = 0);

  void episode(long env_steps, int episode, double episode_return, const UpdateMetrics& metrics,
               double updates_per_second);
  void evaluation(long env_steps, const EvalResult& result);
  /// A row of eval_levels.csv (written from the first such row on): an
  /// evaluation under visual level `level` at `strength`, held-out worlds.
  void level_evaluation(long env_steps, const std::string& level, double strength, const EvalResult& result);
  /// Bytes written so far, what a checkpoint records.
  std::uint64_t train_bytes() const;
  std::uint64_t eval_bytes() const;
  std::uint64_t levels_bytes() const;

 private:
  explicit RunLog(const std::string& dir);
  std::string train_path_, eval_path_, levels_path_;
  std::ofstream train_, eval_, levels_;
};

}  // namespace rltsc_agent
