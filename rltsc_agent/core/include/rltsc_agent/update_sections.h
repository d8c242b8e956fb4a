#pragma once

// Where an update's time goes, part by part: Learner::update marks each of
// its parts (augment, encode, critic_loss with td_target inside it,
// contrastive_loss, step_representation, update_actor_and_alpha,
// update_targets) as a torch RecordFunction user scope, and the Trainer its
// own (choose_action, sample_batch, update, step_environment, record_step,
// run_evaluation, save_checkpoint, report_progress). While a SectionTimer
// lives, it times those scopes on its thread. Torch's own ops are not
// recorded: the timer costs a few microseconds an update, not the
// profiler's 5x.

#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace rltsc_agent {

class SectionTimer {
 public:
  struct Section {
    std::string name;
    int depth = 0;  ///< 0: entered outside any other part; n: inside a part of depth n - 1
    long calls = 0;
    double total_s = 0;  ///< wall time inside it, nested parts included
    double self_s = 0;   ///< total_s less its nested parts
  };

  /// Starts timing this thread's user scopes. One timer a thread at a time.
  /// `wait`, where given, runs before each reading of the clock: on a GPU,
  /// a synchronize, so that a part is timed with its kernels and not just
  /// their launches (at the price of the overlap between parts).
  explicit SectionTimer(std::function<void()> wait = {});
  ~SectionTimer();
  SectionTimer(const SectionTimer&) = delete;
  SectionTimer& operator=(const SectionTimer&) = delete;

  /// The parts seen so far, in the order each was first entered.
  const std::vector<Section>& sections() const { return sections_; }

  /// The parts as a table, one line each (nested parts indented), then the
  /// time outside the depth-0 parts and `wall_s` itself: each part's self
  /// and total time times `scale` / `per` (1e3 and the update count: ms an
  /// update), its share of `wall_s`, its calls / `per`. `heading` names the
  /// unit; every line starts with `indent`.
  std::string table(double wall_s, double per, double scale, const std::string& heading,
                    const std::string& indent = "") const;

  // Called by the scope callbacks.
  void enter(const char* name);
  void leave();

 private:
  struct Open {
    size_t section;
    std::chrono::steady_clock::time_point start;
    double nested_s;
  };
  std::vector<Section> sections_;
  std::vector<Open> open_;
  std::function<void()> wait_;
  std::uint64_t callback_;
};

}  // namespace rltsc_agent
