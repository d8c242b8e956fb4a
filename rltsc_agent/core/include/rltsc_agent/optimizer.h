#pragma once

// The learner's optimiser: torch's Adam, stepped in one pass per parameter.

#include <torch/torch.h>

namespace rltsc_agent {

/// The Adam state `optimizer` holds for `parameter`, found as torch keys it
/// (the TensorImpl's address: as text in libtorch 1.x, the pointer in 2.x);
/// null before the parameter's first step.
const torch::optim::AdamParamState* adam_state(const torch::optim::Optimizer& optimizer,
                                               const torch::Tensor& parameter);

/// torch::optim::Adam with a step that reads and writes each parameter and its
/// moments once, threads over the elements, instead of torch's eight tensor
/// operations a parameter (each a pass over memory, and each dispatched on
/// the calling thread). The update is Adam's (Kingma & Ba, with torch's
/// placement of eps and its L2 weight decay); the state is torch's own, under
/// torch's keys, so checkpoints load into either class. A parameter the pass
/// does not take (not fp32 on the CPU, or a gradient or moment laid out
/// otherwise than the parameter: see takes_in_one_pass) is stepped in torch's
/// tensor ops; amsgrad leaves the whole step to torch::optim::Adam. Results
/// equal torch's within a rounding per operation: torch's vector kernels fuse
/// some multiply-adds that this loop keeps apart, or the other way round.
class FusedAdam : public torch::optim::Adam {
 public:
  using torch::optim::Adam::Adam;
  torch::Tensor step(LossClosure closure = nullptr) override;

  /// Whether the next step takes this parameter (with a gradient) in the single
  /// pass: fp32 on the CPU, dense (any layout: channels-last weights too), its
  /// gradient and moments with the parameter's strides.
  bool takes_in_one_pass(const torch::Tensor& parameter) const;

 private:
  torch::optim::AdamParamState& state_of(const torch::Tensor& parameter);
  static bool fits_one_pass(const torch::Tensor& parameter, const torch::optim::AdamParamState* state);
};

}  // namespace rltsc_agent
