#pragma once

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <vector>

#include "rltsc_agent/environment_source.h"
#include "rltsc_agent/learner.h"

namespace rltsc_agent {

/// Mean and spread of evaluation returns.
struct EvalResult {
  double mean = 0, std = 0;
  std::vector<double> returns;
};

/// Mean and population standard deviation of `returns`.
EvalResult summarize(std::vector<double> returns);

/// What the learner acts on: the stacked frames, or the state vector.
torch::Tensor policy_observation(bool pixels, const FrameStack& frames, const rltsc_sim::TimeStep& step);

/// Shown every time step of an evaluation: the reset's (with an empty
/// action), then each step's with the action that led to it.
using StepObserver =
    std::function<void(int episode, const rltsc_sim::TimeStep& step, const std::vector<double>& action)>;

/// Thrown by evaluate_policy when its `stop` says so: the evaluation is
/// abandoned between two steps.
struct EvaluationStopped : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// `episodes` episodes of the learner's deterministic policy on unshifted
/// observations from `source`; episode e starts from seed_of(e). An episode
/// the source loses (EpisodeInterrupted) is run again with its seed (an
/// observer sees it again from its reset). `stop`, asked before every reset
/// and step: true abandons the evaluation (EvaluationStopped).
EvalResult evaluate_policy(Learner& learner, EnvironmentSource& source, int frame_stack, int episodes,
                           const std::function<std::uint64_t(int)>& seed_of, const StepObserver& observe = {},
                           const std::function<bool()>& stop = {});

}  // namespace rltsc_agent
