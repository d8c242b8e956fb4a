#include "rltsc_agent/optimizer.h"

#include <ATen/Parallel.h>

#include <cmath>
#include <sstream>
#include <string>
#include <type_traits>

namespace rltsc_agent {
namespace {

/// torch keys an optimiser's state by the parameter's TensorImpl: its address
/// as text in libtorch 1.x, the pointer itself in 2.x.
template <typename Key>
Key state_key(const torch::Tensor& parameter) {
  if constexpr (std::is_same_v<Key, std::string>) {
    std::ostringstream address;
    address << parameter.unsafeGetTensorImpl();
    return address.str();
  } else {
    return parameter.unsafeGetTensorImpl();
  }
}

/// One step's constants, in the float arithmetic torch's kernels use.
struct AdamStep {
  float beta1, one_minus_beta1, beta2, one_minus_beta2, sqrt_bias_correction2, eps, neg_step_size,
      weight_decay;
};

/// Each element as torch's ops compute it, in their order: grad + wd p;
/// m b1 + (1 - b1) g; v b2 + ((1 - b2) g) g; sqrt(v) / sqrt(bc2) + eps;
/// p + (-lr / bc1) m / denom. Cloned for AVX-512 and AVX2: in the baseline's
/// 4-wide SSE the square root and the two divisions, not memory, set the pace.
__attribute__((target_clones("avx512f", "avx2", "default"))) void adam_elements(
    float* param, const float* grad, float* exp_avg, float* exp_avg_sq, int64_t begin, int64_t end,
    const AdamStep& c, bool weight_decay) {
  for (int64_t i = begin; i < end; ++i) {
    const float g = weight_decay ? grad[i] + c.weight_decay * param[i] : grad[i];
    const float m = exp_avg[i] * c.beta1 + c.one_minus_beta1 * g;
    const float v = exp_avg_sq[i] * c.beta2 + c.one_minus_beta2 * g * g;
    exp_avg[i] = m;
    exp_avg_sq[i] = v;
    const float denom = std::sqrt(v) / c.sqrt_bias_correction2 + c.eps;
    param[i] = param[i] + c.neg_step_size * m / denom;
  }
}

bool fp32_cpu_dense(const torch::Tensor& t) {
  return t.defined() && t.device().is_cpu() && t.layout() == torch::kStrided &&
         t.scalar_type() == torch::kFloat && t.is_non_overlapping_and_dense();
}

/// Adam on one parameter in tensor ops, torch's own sequence: for what the
/// single pass cannot take (another device, dtype or layout).
void adam_tensor_ops(torch::Tensor& param, const torch::Tensor& grad, torch::optim::AdamParamState& state,
                     const torch::optim::AdamOptions& options, double bias_correction1,
                     double bias_correction2) {
  const double beta1 = std::get<0>(options.betas()), beta2 = std::get<1>(options.betas());
  const torch::Tensor g = options.weight_decay() != 0 ? grad.add(param, options.weight_decay()) : grad;
  state.exp_avg().mul_(beta1).add_(g, 1 - beta1);
  state.exp_avg_sq().mul_(beta2).addcmul_(g, g, 1 - beta2);
  const torch::Tensor denom = (state.exp_avg_sq().sqrt() / std::sqrt(bias_correction2)).add_(options.eps());
  param.addcdiv_(state.exp_avg(), denom, -options.lr() / bias_correction1);
}

}  // namespace

const torch::optim::AdamParamState* adam_state(const torch::optim::Optimizer& optimizer,
                                               const torch::Tensor& parameter) {
  const auto& states = optimizer.state();
  const auto found = states.find(state_key<std::decay_t<decltype(states)>::key_type>(parameter));
  return found == states.end() ? nullptr
                               : static_cast<const torch::optim::AdamParamState*>(found->second.get());
}

bool FusedAdam::fits_one_pass(const torch::Tensor& parameter, const torch::optim::AdamParamState* state) {
  const torch::Tensor& grad = parameter.grad();
  if (!fp32_cpu_dense(parameter) || !fp32_cpu_dense(grad) || grad.strides() != parameter.strides() ||
      grad.sizes() != parameter.sizes())
    return false;
  if (state == nullptr) return true;  // its moments will be made in its layout
  for (const torch::Tensor& moment : {state->exp_avg(), state->exp_avg_sq()}) {
    if (!fp32_cpu_dense(moment) || moment.strides() != parameter.strides() ||
        moment.sizes() != parameter.sizes())
      return false;
  }
  return true;
}

bool FusedAdam::takes_in_one_pass(const torch::Tensor& parameter) const {
  return fits_one_pass(parameter, adam_state(*this, parameter));
}

torch::optim::AdamParamState& FusedAdam::state_of(const torch::Tensor& parameter) {
  auto& slot = state_[state_key<std::decay_t<decltype(state_)>::key_type>(parameter)];
  if (!slot) {  // first step: zero moments, as torch's Adam makes them
    auto state = std::make_unique<torch::optim::AdamParamState>();
    state->step(0);
    state->exp_avg(torch::zeros_like(parameter, torch::MemoryFormat::Preserve));
    state->exp_avg_sq(torch::zeros_like(parameter, torch::MemoryFormat::Preserve));
    slot = std::move(state);
  }
  return static_cast<torch::optim::AdamParamState&>(*slot);
}

torch::Tensor FusedAdam::step(LossClosure closure) {
  for (const auto& group : param_groups_) {
    if (static_cast<const torch::optim::AdamOptions&>(group.options()).amsgrad())
      return torch::optim::Adam::step(closure);
  }
  torch::NoGradGuard no_grad;
  torch::Tensor loss;
  if (closure != nullptr) {
    at::AutoGradMode enable_grad(true);
    loss = closure();
  }
  for (auto& group : param_groups_) {
    const auto& options = static_cast<const torch::optim::AdamOptions&>(group.options());
    const double beta1 = std::get<0>(options.betas()), beta2 = std::get<1>(options.betas());
    for (torch::Tensor& parameter : group.params()) {
      const torch::Tensor& grad = parameter.grad();
      if (!grad.defined()) continue;
      TORCH_CHECK(!grad.is_sparse(), "FusedAdam takes no sparse gradients");
      torch::optim::AdamParamState& state = state_of(parameter);
      const bool one_pass = fits_one_pass(parameter, &state);
      state.step(state.step() + 1);
      const double bias_correction1 = 1 - std::pow(beta1, state.step());
      const double bias_correction2 = 1 - std::pow(beta2, state.step());
      if (!one_pass) {
        adam_tensor_ops(parameter, grad, state, options, bias_correction1, bias_correction2);
        continue;
      }
      const AdamStep c{static_cast<float>(beta1),
                       static_cast<float>(1 - beta1),
                       static_cast<float>(beta2),
                       static_cast<float>(1 - beta2),
                       static_cast<float>(std::sqrt(bias_correction2)),
                       static_cast<float>(options.eps()),
                       static_cast<float>(-options.lr() / bias_correction1),
                       static_cast<float>(options.weight_decay())};
      // Equal strides, dense: element i of each tensor is at the same offset, whatever the layout.
      float* param = parameter.data_ptr<float>();
      float* exp_avg = state.exp_avg().data_ptr<float>();
      float* exp_avg_sq = state.exp_avg_sq().data_ptr<float>();
      const float* g = grad.data_ptr<float>();
      const bool weight_decay = options.weight_decay() != 0;
      at::parallel_for(0, parameter.numel(), at::internal::GRAIN_SIZE, [&](int64_t begin, int64_t end) {
        adam_elements(param, g, exp_avg, exp_avg_sq, begin, end, c, weight_decay);
      });
      // Written through raw pointers: the version counters say so, as an in-place op's would
      // (autograd's checks and NhwcColumnsCache read them).
      for (const torch::Tensor* written : {&parameter, &state.exp_avg(), &state.exp_avg_sq()}) {
        written->unsafeGetTensorImpl()->bump_version();
      }
    }
  }
  return loss;
}

}  // namespace rltsc_agent
