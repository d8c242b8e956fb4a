#pragma once

// The learner's optimiser: torch's Adam, stepped in one pass per parameter.

#include <torch/torch.h>

namespace rltsc_agent {

/// torch::optim::Adam with a step that reads and writes each parameter and its
/// moments once, threads over the elements, instead of torch's eight tensor
/// operations a parameter (each a pass over memory, and each dispatched on
/// the calling thread). The update is Adam's (Kingma & Ba, with torch's
/// placement of eps and its L2 weight decay); the state is torch's own, under
/// torch's keys, so checkpoints load into either class. A step with a
/// parameter this pass does not take (not a dense contiguous fp32 CPU tensor,
/// or amsgrad) is left to torch::optim::Adam::step whole. Results equal
/// torch's within a rounding per operation: torch's vector kernels fuse some
/// multiply-adds that this loop keeps apart, or the other way round.
class FusedAdam : public torch::optim::Adam {
 public:
  using torch::optim::Adam::Adam;
  torch::Tensor step(LossClosure closure = nullptr) override;

 private:
  bool fusable() const;
  torch::optim::AdamParamState& state_of(const torch::Tensor& parameter);
};

}  // namespace rltsc_agent
