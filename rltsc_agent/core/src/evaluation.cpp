#include "rltsc_agent/evaluation.h"

#include <cstdio>

#include "rltsc_sim/statistics.h"

namespace rltsc_agent {

EvalResult summarize(std::vector<double> returns) {
  const rltsc_sim::MeanStd stats = rltsc_sim::mean_and_std(returns);
  EvalResult r;
  r.mean = stats.mean;
  r.std = stats.std;
  r.returns = std::move(returns);
  return r;
}

torch::Tensor policy_observation(bool pixels, const FrameStack& frames, const rltsc_sim::TimeStep& step) {
  if (!pixels) return torch::tensor(std::vector<float>(step.state.begin(), step.state.end()));
  return frames.observation();
}

EvalResult evaluate_policy(Learner& learner, EnvironmentSource& source, int frame_stack, int episodes,
                           const std::function<std::uint64_t(int)>& seed_of, const StepObserver& observe,
                           const std::function<bool()>& stop) {
  const bool pixels = learner.config().pixels();
  auto check_stop = [&] {
    if (stop && stop()) throw EvaluationStopped("evaluation on '" + source.name() + "' stopped");
  };
  std::vector<double> returns;
  FrameStack frames(frame_stack);
  for (int e = 0; e < episodes; ++e) {
    try {
      check_stop();
      rltsc_sim::TimeStep step = source.reset(seed_of(e));
      if (pixels) frames.start(step.frame);
      if (observe) observe(e, step, {});
      double total = 0;
      while (!step.last()) {
        check_stop();
        const std::vector<float> a = learner.act(policy_observation(pixels, frames, step), true);
        const std::vector<double> action(a.begin(), a.end());
        step = source.step(action);
        if (pixels) frames.push(step.frame);
        total += step.reward;
        if (observe) observe(e, step, action);
      }
      returns.push_back(total);
    } catch (const EpisodeInterrupted& interrupted) {
      std::fprintf(stderr, "evaluation episode %d on '%s' lost (%s); running it again\n", e,
                   source.name().c_str(), interrupted.what());
      --e;
    }
  }
  return summarize(returns);
}

}  // namespace rltsc_agent
