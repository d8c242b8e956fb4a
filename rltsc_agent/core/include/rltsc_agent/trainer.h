#pragma once

#include <fstream>
#include <memory>
#include <random>

#include "rltsc_agent/config.h"
#include "rltsc_agent/learner.h"
#include "rltsc_agent/replay_buffer.h"
#include "rltsc_sim/environment.h"

namespace rltsc_agent {

/// Mean and spread of evaluation returns.
struct EvalResult {
  double mean = 0, std = 0;
  std::vector<double> returns;
};

/// The in-process trainer: a learner against rltsc_sim environments directly,
/// with periodic evaluation on its own environment, CSV logs and a progress
/// line. No ROS.
///
/// Output folder: config.yaml (the resolved config), train.csv (one row per
/// training episode), eval.csv (one row per evaluation), learner.pt (the
/// final networks), checkpoint/ (everything needed to resume: learner,
/// replay buffer, environment and trainer state; replaced atomically, so an
/// interrupted write leaves the previous checkpoint whole).
///
/// Schedule: evaluate at 0 and every eval_every environment steps, and at
/// the end if that is not on the schedule; checkpoint every
/// checkpoint_every steps and at the end. A run stopped at a checkpoint and
/// resumed with train.resume continues bit-identically.
class Trainer {
 public:
  explicit Trainer(const ResolvedConfig& config);

  /// Runs to train.env_steps; returns the last evaluation.
  EvalResult run();

  /// Writes the checkpoint folder `dir` atomically (via dir.tmp + rename).
  void save_checkpoint(const std::string& dir);
  /// Continues from a checkpoint folder. Throws std::runtime_error naming
  /// the file if anything is missing, truncated or of another run's shape;
  /// nothing is changed then.
  void load_checkpoint(const std::string& dir);

  /// eval_episodes episodes with the deterministic policy on unshifted
  /// observations, on the evaluation environment.
  EvalResult evaluate();

  Learner& learner() { return *learner_; }

 private:
  torch::Tensor observation(const rltsc_sim::Environment& env, const rltsc_sim::TimeStep& step) const;
  std::vector<double> choose_action(const rltsc_sim::TimeStep& step);
  void record_first(const rltsc_sim::TimeStep& step);
  void log_progress(double seconds);
  void run_evaluation();
  void agent_step();
  double updates_per_second() const { return update_seconds_ > 0 ? updates_ / update_seconds_ : 0; }

  ResolvedConfig config_;
  std::unique_ptr<rltsc_sim::Environment> env_, eval_env_;
  std::unique_ptr<Learner> learner_;
  std::unique_ptr<ReplayBuffer> buffer_;
  std::mt19937_64 rng_;
  std::ofstream train_csv_, eval_csv_;
  // Run state; all of it goes into checkpoints.
  rltsc_sim::TimeStep step_;
  long env_steps_ = 0;
  long agent_steps_ = 0;
  long next_eval_ = 0;
  long next_checkpoint_ = 0;
  int episode_ = 0;
  int eval_index_ = 0;
  double episode_return_ = 0;
  double last_return_ = 0;
  long updates_ = 0;
  double update_seconds_ = 0;
  EvalResult last_eval_;
  UpdateMetrics last_metrics_;
};

}  // namespace rltsc_agent
