// rltsc_precision_check: what bf16 does to one update. A checkpoint's learner
// is loaded twice, into an fp32 learner and a bf16 one (encoders, MLP hidden
// layers, fused convolutions as the defaults set them on this CPU), and one
// update's gradients are taken both ways on the same batch of the
// checkpoint's own replay frames, with the same shifts and noise (the same
// RNG state), without stepping. Printed per parameter group: the cosine
// between the bf16 and fp32 gradients, their relative norm error, and the
// cosine between this batch's fp32 gradient and the last batch's (the
// sampling noise to read the first against); and
// the differences of the Q values, log-probabilities and InfoNCE logits, and
// in how many samples min(Q1, Q2) in J_pi takes the other critic (a switch
// of head turns the actor's gradient with no loss of precision behind it).
// --low KEY=VALUE (repeatable) changes the low-precision learner's settings:
// bf16_mlp=false keeps the MLPs in fp32, and bf16=false bf16_mlp=false
// fused_conv=false conv_weight_grad=false with channels_last=true compares
// fp32 with fp32 in another memory layout, the floor of reordered sums.
//   rltsc_precision_check CHECKPOINT [--batch 128] [--seed 0] [--batches 3] [--low KEY=VALUE]...

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "rltsc_agent/checkpoint.h"
#include "rltsc_agent/environment_source.h"
#include "rltsc_agent/trainer.h"

namespace {

using namespace rltsc_agent;

// One update's pieces, from the learner's own functions, no step taken.
struct UpdateParts {
  std::map<std::string, torch::Tensor> gradients;  // "group: parameter" -> gradient, flattened
  torch::Tensor q1, q2, log_prob, logits;
  torch::Tensor policy_takes_q1;  // per sample: min(Q1, Q2) at the policy's action is Q1
};

std::string group_of(const std::string& name) {
  const std::string head = name.substr(0, name.find('.'));
  if (head == "projection" || head == "prediction" || head == "bilinear_w") return "projection+prediction+W";
  return head;
}

void add_gradients(UpdateParts& parts, const std::string& loss_name, const torch::Tensor& loss,
                   const std::map<std::string, torch::Tensor>& parameters) {
  std::vector<std::string> names;
  std::vector<torch::Tensor> inputs;
  for (const auto& [name, parameter] : parameters) {
    if (!parameter.requires_grad()) continue;
    names.push_back(name);
    inputs.push_back(parameter);
  }
  const auto grads =
      torch::autograd::grad({loss}, inputs, {}, /*retain_graph=*/true, false, /*allow_unused=*/true);
  for (size_t i = 0; i < names.size(); ++i) {
    if (!grads[i].defined()) continue;  // this loss does not reach it
    parts.gradients[loss_name + " / " + group_of(names[i]) + "|" + names[i]] =
        grads[i].to(torch::kFloat).reshape(-1);
  }
}

// fp32_heads: where min(Q1, Q2) took Q1 in the fp32 learner's update (none:
// this is the fp32 learner); "J_pi at fp32's heads" takes those heads.
UpdateParts take_update(Learner& learner, const Batch& batch, const torch::Tensor& fp32_heads = {}) {
  UpdateParts parts;
  UpdateMetrics m;
  const AugmentedBatch views = learner.augment(batch);
  const Learner::Encodings h = learner.encode(views);
  const torch::Tensor td = learner.critic_loss(h, views, m);
  const TwinQ q = learner.critic_estimates(h, views.action);
  parts.q1 = q.first.detach().to(torch::kFloat);
  parts.q2 = q.second.detach().to(torch::kFloat);
  const torch::Tensor nce = learner.contrastive_loss(h, m, &parts.logits);
  const Learner::PolicyLosses policy = learner.actor_and_alpha_losses(h);
  parts.log_prob = policy.log_prob.detach();
  parts.policy_takes_q1 = (policy.q1 <= policy.q2).detach();
  const torch::Tensor heads = fp32_heads.defined() ? fp32_heads : parts.policy_takes_q1;
  const torch::Tensor actor_at_fp32_heads =
      (learner.alpha().detach() * policy.log_prob - torch::where(heads, policy.q1, policy.q2)).mean();
  const auto parameters = learner.named_parameters();
  add_gradients(parts, "J_Q", td, parameters);
  add_gradients(parts, "InfoNCE", nce, parameters);
  std::map<std::string, torch::Tensor> policy_parameters;
  for (const auto& [name, parameter] : parameters) {
    if (name.rfind("actor", 0) == 0) policy_parameters[name] = parameter;  // J_pi steps the actor only
  }
  add_gradients(parts, "J_pi", policy.actor, policy_parameters);
  add_gradients(parts, "J_pi at fp32's heads", actor_at_fp32_heads, policy_parameters);
  return parts;
}

// The run's settings in fp32 throughout, or with every bf16 path this CPU's
// defaults take (bf16 encoders and MLPs, NHWC, the fused convolutions).
ResolvedConfig with_precision(ResolvedConfig config, bool bf16) {
  const std::string on = bf16 ? "true" : "false", automatic = bf16 ? "auto" : "false";
  for (const std::string key : {"bf16", "bf16_mlp", "channels_last"}) apply_setting(config, key, on);
  for (const std::string key : {"fused_conv", "conv_weight_grad"}) apply_setting(config, key, automatic);
  return config;
}

double cosine(const torch::Tensor& a, const torch::Tensor& b) {
  return (a * b).sum().item<double>() / (a.norm().item<double>() * b.norm().item<double>());
}

double relative_difference(const torch::Tensor& low, const torch::Tensor& exact) {
  return (low - exact).abs().max().item<double>() / std::max(exact.abs().mean().item<double>(), 1e-12);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || std::string(argv[1]) == "--help") {
    std::printf(
        "usage: rltsc_precision_check CHECKPOINT [--batch 128] [--seed 0] [--batches 3] [--low "
        "KEY=VALUE]...\n");
    return argc < 2 ? 2 : 0;
  }
  const std::string checkpoint = argv[1];
  int batch_size = 128, batches = 3;
  std::uint64_t seed = 0;
  std::vector<std::pair<std::string, std::string>> low_settings;
  for (int i = 2; i + 1 < argc; i += 2) {
    const std::string arg = argv[i];
    if (arg == "--batch")
      batch_size = std::stoi(argv[i + 1]);
    else if (arg == "--seed")
      seed = std::stoull(argv[i + 1]);
    else if (arg == "--batches")
      batches = std::stoi(argv[i + 1]);
    else if (arg == "--low") {
      const std::string setting = argv[i + 1];
      const size_t equals = setting.find('=');
      if (equals == std::string::npos || equals == 0) {
        std::fprintf(stderr, "rltsc_precision_check: --low takes KEY=VALUE, not '%s'\n", setting.c_str());
        return 2;
      }
      low_settings.emplace_back(setting.substr(0, equals), setting.substr(equals + 1));
    } else {
      std::fprintf(stderr, "rltsc_precision_check: unknown argument '%s'\n", arg.c_str());
      return 2;
    }
  }
  try {
    const CheckpointRun run = checkpoint_run(checkpoint);
    const ResolvedConfig exact = with_precision(run.config, false);
    ResolvedConfig low = with_precision(run.config, true);
    for (const auto& [key, value] : low_settings) apply_setting(low, key, value);
    if (low.agent.use_bf16() && !cpu_has_native_bf16())
      throw std::runtime_error(
          "this CPU has no native bf16: nothing to compare (--low bf16=false compares fp32 paths)");
    prepare_training_process(exact.agent);
    LocalEnvironment env(env_config(run.config));
    const ObservationSpec spec = observation_spec(env.spec(), run.config.agent.frame_stack);
    std::vector<int64_t> frame_shape = {env.spec().image_channels, env.spec().image_height,
                                        env.spec().image_width};
    ReplayBuffer buffer(run.config.agent.replay_capacity, frame_shape, env.spec().state_dim,
                        env.spec().action_dim, run.config.agent.frame_stack);
    Learner exact_learner(exact.agent, spec, 0), low_learner(low.agent, spec, 0);
    const std::string dir = std::filesystem::path(run.learner_path).parent_path().string();
    read_checkpoint(dir, exact_learner, {&buffer}, run.config.train.eval_every);
    low_learner.load(run.learner_path);
    std::printf("checkpoint %s: %s on %s, %ld transitions of replay; batch %d\nlow-precision learner: %s\n",
                checkpoint.c_str(), run.config.agent.mode.c_str(), run.config.train.task.c_str(),
                static_cast<long>(buffer.size()), batch_size, encoder_precision(low.agent).c_str());
    std::mt19937_64 rng(seed);
    // The scale to read a cosine against: how far apart two batches' fp32
    // gradients point (the sampling noise every update has anyway).
    std::map<std::string, torch::Tensor> last_batch_g32;
    for (int b = 0; b < batches; ++b) {
      const Batch batch = buffer.sample(batch_size, rng);
      // The same RNG state for both: the same shifts and policy noise.
      const torch::Tensor generator_state = exact_learner.generator().get_state();
      low_learner.generator().set_state(generator_state);
      const UpdateParts exact_parts = take_update(exact_learner, batch);
      const UpdateParts low_parts = take_update(low_learner, batch, exact_parts.policy_takes_q1);
      std::printf("\nbatch %d of %d\n%-48s %9s %16s %18s\n", b + 1, batches, "loss / parameter group",
                  "cosine", "|g16-g32|/|g32|", "fp32, last batch");
      std::map<std::string, std::pair<std::vector<torch::Tensor>, std::vector<torch::Tensor>>> groups;
      for (const auto& [key, gradient] : exact_parts.gradients) {
        const std::string group = key.substr(0, key.find('|'));
        groups[group].first.push_back(gradient);
        groups[group].second.push_back(low_parts.gradients.at(key));
      }
      for (const auto& [group, pair] : groups) {
        const torch::Tensor g32 = torch::cat(pair.first).to(torch::kDouble),
                            g16 = torch::cat(pair.second).to(torch::kDouble);
        const double error = (g16 - g32).norm().item<double>() / g32.norm().item<double>();
        const auto last = last_batch_g32.find(group);
        char across[32] = "-";
        if (last != last_batch_g32.end())
          std::snprintf(across, sizeof across, "%.5f", cosine(g32, last->second));
        std::printf("%-48s %9.5f %16.4f %18s\n", group.c_str(), cosine(g32, g16), error, across);
        last_batch_g32[group] = g32;
      }
      std::printf("Q1, Q2: largest |q16 - q32| over mean |q32|: %.2e, %.2e (mean |q32| %.3f)\n",
                  relative_difference(low_parts.q1, exact_parts.q1),
                  relative_difference(low_parts.q2, exact_parts.q2),
                  exact_parts.q1.abs().mean().item<double>());
      std::printf("log-probabilities: largest difference %.2e (mean |log pi| %.3f)\n",
                  (low_parts.log_prob - exact_parts.log_prob).abs().max().item<double>(),
                  exact_parts.log_prob.abs().mean().item<double>());
      std::printf("InfoNCE logits: largest difference %.2e (mean |logit| %.3f)\n",
                  (low_parts.logits.to(torch::kFloat) - exact_parts.logits).abs().max().item<double>(),
                  exact_parts.logits.abs().mean().item<double>());
      std::printf(
          "J_pi: min(Q1, Q2) takes the other critic in %ld of %d samples\n",
          static_cast<long>((low_parts.policy_takes_q1 != exact_parts.policy_takes_q1).sum().item<int64_t>()),
          batch_size);
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_precision_check: %s\n", error.what());
    return 1;
  }
  return 0;
}
