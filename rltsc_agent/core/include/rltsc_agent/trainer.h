#pragma once

#include <atomic>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rltsc_agent/config.h"
#include "rltsc_agent/environment_source.h"
#include "rltsc_agent/evaluation.h"
#include "rltsc_agent/learner.h"
#include "rltsc_agent/replay_buffer.h"
#include "rltsc_agent/run_log.h"
#include "rltsc_agent/run_state.h"
#include "rltsc_sim/environment.h"

namespace rltsc_agent {

/// The in-process environment a run trains and evaluates on: its task,
/// action repeat and frame stack, rendering for the pixel modes.
rltsc_sim::EnvironmentConfig env_config(const ResolvedConfig& config);
/// The evaluation's: env_config with eval_randomize.* over randomize.*, on
/// held-out worlds; `level` (non-empty) sets the visual level.
rltsc_sim::EnvironmentConfig eval_env_config(const ResolvedConfig& config, const std::string& level = "");

/// The trainer: a learner against environment sources (in this process, or
/// simulator nodes through ROS in the agent node), with periodic evaluation
/// on a source of its own, CSV logs and a progress line.
///
/// Output folder: config.yaml (the resolved config), train.csv and eval.csv
/// (RunLog), learner.pt (the final networks), checkpoint/ (checkpoint.h:
/// learner, replay buffers and the RunState; replaced atomically, so an
/// interrupted write leaves the previous checkpoint whole).
///
/// Schedule: evaluate at 0 and every eval_every environment steps, and at
/// the end if that is not on the schedule; checkpoint every
/// checkpoint_every steps, at the end and when stopped. A run stopped at a
/// checkpoint and resumed with train.resume continues bit-identically if its
/// sources are restorable (in-process); others start a new episode.
///
/// Several training sources are stepped concurrently, each its own
/// transition stream (and replay buffer of capacity / N); every agent step
/// of every stream brings updates_per_step updates.
class Trainer {
 public:
  /// In-process environments for training and evaluation.
  explicit Trainer(const ResolvedConfig& config);
  /// Given sources; their specs must agree with each other and the config
  /// (task, action repeat), else std::invalid_argument.
  Trainer(const ResolvedConfig& config, std::vector<std::unique_ptr<EnvironmentSource>> training,
          std::unique_ptr<EnvironmentSource> evaluation);

  /// Runs to train.env_steps, or until request_stop(); returns the last
  /// evaluation. Every exit writes the checkpoint exactly once: finished,
  /// stopped (during a step, a reset or an evaluation) or failed; a failure
  /// (SourceFailed for a training source, the source's own error from an
  /// evaluation or a reset) is rethrown after it. An evaluation that a stop
  /// or a failure cut short is run again first thing on resume.
  EvalResult run();
  /// Safe from a signal handler: run() checkpoints and returns after the
  /// agent step in progress, or between two steps of an evaluation.
  void request_stop() { stop_requested_ = true; }
  bool stop_requested() const { return stop_requested_; }
  /// Called at every progress line and after every evaluation; replaces
  /// printing the progress line to stdout.
  void set_progress_callback(std::function<void(const TrainerProgress&)> callback) {
    progress_callback_ = std::move(callback);
  }
  TrainerProgress progress() const;

  /// Writes the checkpoint folder `dir` (write_checkpoint).
  void save_checkpoint(const std::string& dir);
  /// Checkpoints this trainer has written whole.
  int checkpoints_written() const { return checkpoints_written_; }
  /// Continues from a checkpoint folder. Throws std::runtime_error naming
  /// the file if anything is missing, truncated or of another run's shape;
  /// nothing is changed then.
  void load_checkpoint(const std::string& dir);

  /// eval_episodes episodes with the deterministic policy on unshifted
  /// observations, on the evaluation source.
  EvalResult evaluate();

  Learner& learner() { return *learner_; }

 private:
  /// One training source and the episode it is in.
  struct Stream {
    std::unique_ptr<EnvironmentSource> source;
    std::unique_ptr<ReplayBuffer> buffer;
    FrameStack frames{0};
    rltsc_sim::TimeStep step;
    double episode_return = 0;
    /// No episode to continue: resumed without the source's state, the source
    /// failed, or its reset has not come back yet.
    bool needs_reset = false;
  };

  void check_sources() const;
  /// The output folder, the log and config.yaml; loads train.resume. True
  /// for a fresh run.
  bool open_run();
  /// Starts or continues the streams and trains to the end or a stop; throws
  /// what fails.
  void train_to_end(bool fresh, const std::function<double()>& elapsed);
  std::unique_ptr<ReplayBuffer> make_buffer() const;
  std::vector<double> choose_action(const Stream& stream);
  void start_episode(Stream& stream, std::optional<std::uint64_t> seed);
  void record_step(Stream& stream, const std::vector<double>& action);
  Batch sample_batch();
  void report_progress(double seconds);
  void run_evaluation();
  EvalResult evaluate_on(EnvironmentSource& source);
  void agent_step();
  double updates_per_second() const {
    return run_.update_seconds > 0 ? run_.updates / run_.update_seconds : 0;
  }

  ResolvedConfig config_;
  std::string task_name_;  ///< what the sources must report: task_name(config_.train.task)
  std::vector<Stream> streams_;
  std::unique_ptr<EnvironmentSource> eval_source_;
  /// eval_levels: one in-process source per extra visual level.
  std::vector<std::pair<std::string, std::unique_ptr<LocalEnvironment>>> level_sources_;
  std::unique_ptr<Learner> learner_;
  RunState run_;  ///< counters, RNG, last results; its streams are filled at checkpoints
  std::optional<RunLog> log_;
  std::atomic<bool> stop_requested_{false};
  std::function<void(const TrainerProgress&)> progress_callback_;
  double elapsed_ = 0;  ///< seconds since this process started training
  // The ETA's rate is measured from here: this session's start, then the
  // first update (random steps before it go ~100x faster than learning ones).
  long eta_origin_steps_ = 0;
  double eta_origin_seconds_ = 0;
  long reported_steps_ = -1;
  int checkpoints_written_ = 0;
};

}  // namespace rltsc_agent
