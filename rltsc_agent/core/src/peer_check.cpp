#include "rltsc_agent/peer_check.h"

#include "rltsc_agent/optimizer.h"

namespace rltsc_agent {

ObservationSpec peer_check_spec() {
  ObservationSpec spec;
  spec.action_dim = 6;
  spec.state_dim = 17;
  spec.channels = 9;
  spec.height = spec.width = 84;
  return spec;
}

Batch peer_check_batch(const ObservationSpec& spec, bool pixels, int batch_size, std::uint64_t seed,
                       int index) {
  // One generator per batch, so that a batch does not depend on the ones before it.
  at::Generator generator =
      at::detail::createCPUGenerator(seed * 1000003 + static_cast<std::uint64_t>(index));
  Batch batch;
  const int64_t n = batch_size;
  if (pixels) {
    const auto bytes = torch::TensorOptions().dtype(torch::kUInt8);
    batch.obs = torch::randint(0, 256, {n, spec.channels, spec.height, spec.width}, generator, bytes);
    batch.next_obs = torch::randint(0, 256, {n, spec.channels, spec.height, spec.width}, generator, bytes);
  } else {
    batch.state = torch::randn({n, spec.state_dim}, generator);
    batch.next_state = torch::randn({n, spec.state_dim}, generator);
  }
  batch.action = torch::rand({n, spec.action_dim}, generator) * 2.0 - 1.0;
  batch.reward = torch::rand({n, 1}, generator);
  batch.discount = torch::ones({n, 1});
  batch.discount.index_put_({torch::indexing::Slice(0, torch::indexing::None, 8)}, 0.0);
  return batch;
}

namespace {

std::map<std::string, torch::Tensor> copies(const std::map<std::string, torch::Tensor>& named) {
  std::map<std::string, torch::Tensor> out;
  for (const auto& [name, value] : named) out[name] = value.detach().clone().contiguous();
  return out;
}

std::map<std::string, torch::Tensor> adam_moments(const Learner& learner) {
  const auto parameters = learner.named_parameters();
  std::map<std::string, torch::Tensor> out;
  for (const auto& [optimiser, adam] : learner.optimizers()) {
    for (const auto& [name, parameter] : parameters) {
      const torch::optim::AdamParamState* state = adam_state(*adam, parameter);
      if (state == nullptr) continue;  // not this optimiser's, or never stepped
      const std::string key = optimiser + "/" + name + "/";
      out[key + "exp_avg"] = state->exp_avg().clone().contiguous();
      out[key + "exp_avg_sq"] = state->exp_avg_sq().clone().contiguous();
      out[key + "step"] = torch::tensor(static_cast<double>(state->step()), torch::kFloat64);
    }
  }
  return out;
}

}  // namespace

PeerCheckRun run_peer_check(const AgentConfig& config, std::uint64_t seed, int batch_size, int updates,
                            const std::set<int>& record_after) {
  const ObservationSpec spec = peer_check_spec();
  Learner learner(config, spec, seed);
  PeerCheckRun run;
  run.initial = copies(learner.named_parameters());
  std::map<std::string, torch::Tensor>* draws = nullptr;
  learner.on_draw = [&draws](const std::string& what, const torch::Tensor& draw) {
    if (draws) (*draws)[what] = draw.detach().clone().contiguous();
  };
  for (int k = 1; k <= updates; ++k) {
    run.batches.push_back(peer_check_batch(spec, config.pixels(), batch_size, seed, k - 1));
    run.draws.emplace_back();
    draws = &run.draws.back();
    run.metrics.push_back(learner.update(run.batches.back()));
    draws = nullptr;
    if (record_after.count(k)) {
      run.parameters[k] = copies(learner.named_parameters());
      run.adam_states[k] = adam_moments(learner);
    }
  }
  return run;
}

std::vector<double> fingerprint(const torch::Tensor& value) {
  const torch::Tensor x = value.detach().to(torch::kFloat64).flatten();
  const int64_t n = x.numel();
  return {x.sum().item<double>(), x.pow(2).sum().item<double>(), x.abs().sum().item<double>(),
          x[0].item<double>(),    x[n / 2].item<double>(),       x[n - 1].item<double>()};
}

}  // namespace rltsc_agent
