// rltsc_learner_bench: updates per second of every mode at batch 128 and 512
// on random 84x84x9 batches (state batches for sac_state), the FLOPs one
// update does (counted from the layer shapes), the GFLOP/s achieved, and
// the ratio to a large matrix product's GFLOP/s measured right before and
// right after those updates.
// With sections=1, each row is followed by the same number of updates again
// timed part by part (SectionTimer): where an update's time goes.
//   rltsc_learner_bench [updates=N] [modes=rltsc,curl,...] [batches=128,512] [sections=1] [key=value ...]

#include <sys/resource.h>
#include <torch/cuda.h>

#include <chrono>
#include <cstdio>
#include <sstream>

#include "rltsc_agent/augmentation.h"
#include "rltsc_agent/conv_weight_grad.h"
#include "rltsc_agent/learner.h"
#include "rltsc_agent/optimizer.h"
#include "rltsc_agent/update_sections.h"

namespace {

using namespace rltsc_agent;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

std::vector<std::string> split(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.push_back(item);
  return out;
}

// Multiply-adds x 2 of one sample through an encoder: the whole forward
// (every Conv2d and the fc) and its stem alone, from a forward pass's shapes.
struct EncoderFlops {
  double forward = 0, stem = 0;
  // A backward computes every layer's input and weight gradients (2x its
  // forward), except the stem's input gradient: the views need none.
  double backward() const { return 2 * forward - stem; }
};

EncoderFlops encoder_flops(EncoderImpl& encoder, int64_t channels, int64_t height, int64_t width) {
  EncoderFlops flops;
  torch::NoGradGuard no_grad;
  torch::Tensor x = torch::zeros({1, channels, height, width});
  auto conv_flops = [](torch::nn::Conv2dImpl& conv, const torch::Tensor& out) {
    const auto& w = conv.weight;
    return 2.0 * w.size(0) * w.size(1) * w.size(2) * w.size(3) * out.size(2) * out.size(3);
  };
  torch::Tensor h = encoder.stem(x / 255.0);
  flops.stem = conv_flops(*encoder.stem, h);
  flops.forward = flops.stem;
  for (auto& module : *encoder.convs) {
    auto* conv = module->as<torch::nn::Conv2d>();
    h = conv->forward(h);
    flops.forward += conv_flops(*conv, h);
  }
  flops.forward += 2.0 * encoder.fc->weight.numel();
  return flops;
}

double mlp_flops(const torch::nn::Module& module) {
  double flops = 0;
  for (const auto& child : module.modules(true)) {
    if (auto* linear = child->as<torch::nn::Linear>()) flops += 2.0 * linear->weight.numel();
  }
  return flops;
}

// FLOPs per sample of one update; an MLP's backward counts 2x its forward.
double update_flops(Learner& learner, const AgentConfig& c, const ObservationSpec& spec) {
  const double critic = mlp_flops(*learner.critic);  // both heads, one sample
  const double actor = mlp_flops(*learner.actor);
  const double actor_share = 1.0 / c.actor_update_every;
  double flops = 0;
  const double views = c.tsc() ? 2 : 1;             // student (+ teacher) through the critic
  flops += critic * views * 3 + critic * views;     // q (fwd+bwd), target (fwd)
  flops += actor;                                   // a' for the target
  flops += actor_share * (3 * actor + 2 * critic);  // actor update: the critic passes dQ/da only
  if (!c.pixels()) return flops;
  const EncoderFlops encoder =
      encoder_flops(*learner.student_encoder, spec.channels, spec.height, spec.width);
  flops += encoder.forward + encoder.backward();                   // student, with gradient
  if (c.separate_contrastive_step()) flops += encoder.backward();  // InfoNCE's own backward through it
  flops += encoder.forward;                                        // teacher
  if (c.tsc() && c.tsc_teacher_grad) flops += encoder.backward();
  // Target encodings: the student on o'_s (the actor's a'), plus the EMA key
  // encoder (curl) or the EMA copies (ema_copy) for the target critic.
  const bool ema = c.tsc_target_encoders == "ema_copy";
  flops += encoder.forward * (1 + (c.curl_encoder() ? 1 : ema ? views : views - 1));
  if (learner.actor_head) flops += (1 + actor_share * 3) * mlp_flops(*learner.actor_head);
  if (learner.projection) flops += 3 * (mlp_flops(*learner.projection) + mlp_flops(*learner.prediction));
  return flops;
}

// Waits for the device's queued work (a no-op on the CPU).
void synchronize(const torch::Device& device) {
  if (device.is_cuda()) torch::cuda::synchronize();
}

// A matrix product's rate on the learner's device: fp32 (BLAS's sgemm on a
// CPU) or bf16 (oneDNN on CPUs with bf16 in hardware; tensor cores on a
// GPU), the two ceilings an update is held against. 2048^3 on a CPU; a GPU
// needs 8192^3 (and more repetitions) to reach its rate.
double matmul_gflops(torch::ScalarType dtype, const torch::Device& device) {
  const int64_t n = device.is_cuda() ? 8192 : 2048;
  // ~0.5 s each on this CPU: bf16's 2048^3 takes ~27 ms, sgemm's ~150.
  const int repeats = device.is_cuda() ? 20 : dtype == torch::kBFloat16 ? 20 : 4;
  const auto options = torch::TensorOptions().device(device);
  const torch::Tensor a = torch::randn({n, n}, options).to(dtype),
                      b = torch::randn({n, n}, options).to(dtype);
  torch::Tensor c = a.mm(b);
  synchronize(device);
  const auto start = Clock::now();
  for (int i = 0; i < repeats; ++i) c = a.mm(b);
  synchronize(device);
  return repeats * 2.0 * n * n * n / seconds_since(start) / 1e9;
}

// The parameters one update steps: the critic's and the contrastive Adam's
// every update, the actor's at its share (actor_update_every).
struct StepSet {
  std::vector<torch::Tensor> parameters;
  double share;
};

std::vector<StepSet> stepped_parameters(Learner& learner, const AgentConfig& c) {
  auto params_of = [](const torch::optim::Optimizer& optimizer) {
    std::vector<torch::Tensor> out;
    for (const auto& group : optimizer.param_groups())
      out.insert(out.end(), group.params().begin(), group.params().end());
    return out;
  };
  std::vector<StepSet> sets{{params_of(learner.critic_optimizer()), 1.0}};
  if (learner.contrastive_optimizer()) sets.push_back({params_of(*learner.contrastive_optimizer()), 1.0});
  sets.push_back({params_of(learner.actor_optimizer()), 1.0 / c.actor_update_every});
  return sets;
}

// Milliseconds of Adam steps an update, torch's Adam and FusedAdam, on
// copies of the learner's parameters with random gradients: each timed over
// 10 steps, alternating, the best of 3 rounds.
std::pair<double, double> adam_ms_per_update(const std::vector<StepSet>& sets, int64_t& values) {
  double torch_ms = 0, fused_ms = 0;
  values = 0;
  for (const StepSet& set : sets) {
    std::vector<torch::Tensor> copies;
    for (const torch::Tensor& p : set.parameters) {
      copies.push_back(p.detach().clone().requires_grad_());
      copies.back().mutable_grad() = torch::randn_like(p) * 1e-2;
      values += p.numel();
    }
    torch::optim::Adam plain(copies, torch::optim::AdamOptions(1e-3));
    FusedAdam fused(copies, torch::optim::AdamOptions(1e-3));
    double best_plain = 1e9, best_fused = 1e9;
    for (int round = 0; round < 4; ++round) {  // the first warms up
      for (auto [optimizer, best] : {std::pair<torch::optim::Adam*, double*>{&plain, &best_plain},
                                     std::pair<torch::optim::Adam*, double*>{&fused, &best_fused}}) {
        const auto start = Clock::now();
        for (int i = 0; i < 10; ++i) optimizer->step();
        if (round > 0) *best = std::min(*best, seconds_since(start) * 1e3 / 10);
      }
    }
    torch_ms += set.share * best_plain;
    fused_ms += set.share * best_fused;
  }
  return {torch_ms, fused_ms};
}

// Milliseconds of the weight and bias gradients of one encoder backward
// (every convolution, at this batch, bf16 channels-last maps as the update
// has them), torch's convolution backward (oneDNN) and conv_weight_grad:
// each the best of 3 rounds after a warm-up, alternating.
std::pair<double, double> weight_grad_ms(EncoderImpl& encoder, int64_t batch, int64_t channels,
                                         int64_t height, int64_t width) {
  torch::NoGradGuard no_grad;
  struct Layer {
    torch::Tensor input, grad_output, low_weight;
    int64_t kernel, stride, padding;
  };
  std::vector<Layer> layers;
  auto low = [](const torch::Tensor& t) {
    return t.to(torch::kBFloat16).contiguous(torch::MemoryFormat::ChannelsLast);
  };
  torch::Tensor x = torch::rand({batch, channels, height, width});
  std::vector<torch::nn::Conv2dImpl*> convs{encoder.stem.get()};
  for (auto& module : *encoder.convs) convs.push_back(module->as<torch::nn::Conv2d>());
  for (torch::nn::Conv2dImpl* conv : convs) {
    const torch::Tensor y = conv->forward(x.to(torch::kFloat).contiguous());
    const int64_t kernel = conv->weight.size(2), stride = conv->options.stride()->at(0);
    // The padding that gives this output size (the options hold it in a variant).
    const int64_t padding = std::max<int64_t>(0, ((y.size(2) - 1) * stride + kernel - x.size(2) + 1) / 2);
    layers.push_back({low(x), low(torch::randn_like(y) * 1e-2), low(conv->weight), kernel, stride, padding});
    x = torch::relu(y);
  }
  for (const Layer& l : layers) {
    if (!conv_weight_grad_applies(l.input, l.grad_output, l.kernel, l.stride, l.padding)) return {0, 0};
  }
  double best_torch = 1e9, best_own = 1e9;
  for (int round = 0; round < 4; ++round) {  // the first warms up
    auto start = Clock::now();
    for (const Layer& l : layers) {
      at::convolution_backward(l.grad_output, l.input, l.low_weight,
                               at::OptionalIntArrayRef(l.low_weight.size(0)), {l.stride, l.stride},
                               {l.padding, l.padding}, {1, 1}, false, {0, 0}, 1, {false, true, true});
    }
    if (round > 0) best_torch = std::min(best_torch, seconds_since(start) * 1e3);
    start = Clock::now();
    for (const Layer& l : layers) conv_weight_grad(l.input, l.grad_output, l.kernel, l.stride, l.padding);
    if (round > 0) best_own = std::min(best_own, seconds_since(start) * 1e3);
  }
  return {best_torch, best_own};
}

long minor_page_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

// Updates until one takes no new pages (at most `most`), then two more:
// the heap grows over an rltsc update's first four or so (at batch 128
// ~85k, 31k, 19k, 4k page faults, then none), and an update that still
// faults takes up to 1.6x the steady one. Returns how many ran.
int warm_up(Learner& learner, const Batch& batch, int most = 12) {
  int updates = 0;
  for (long faults = -1; faults != 0 && updates < most; ++updates) {
    const long before = minor_page_faults();
    learner.update(batch);
    faults = minor_page_faults() - before;
  }
  learner.update(batch);
  learner.update(batch);
  return updates + 2;
}

Batch random_batch(const ObservationSpec& spec, int size, bool pixels) {
  Batch batch;
  batch.action = torch::rand({size, spec.action_dim}) * 2 - 1;
  batch.reward = torch::rand({size, 1});
  batch.discount = torch::ones({size, 1});
  if (pixels) {
    batch.obs = torch::randint(0, 256, {size, spec.channels, spec.height, spec.width}, torch::kUInt8);
    batch.next_obs = torch::randint(0, 256, {size, spec.channels, spec.height, spec.width}, torch::kUInt8);
  } else {
    batch.state = torch::randn({size, spec.state_dim});
    batch.next_state = torch::randn({size, spec.state_dim});
  }
  return batch;
}

// `updates` more updates timed part by part; per update, each part's own
// time (less the parts inside it), its time with them, and its share of the
// update's wall time. On a GPU each part waits for its kernels.
void print_sections(Learner& learner, const Batch& batch, int updates, const torch::Device& device) {
  double wall = 0;
  SectionTimer timer(device.is_cuda() ? std::function<void()>([&device] { synchronize(device); })
                                      : std::function<void()>());
  for (int i = 0; i < updates; ++i) {
    const auto start = Clock::now();
    learner.update(batch);
    synchronize(device);
    wall += seconds_since(start);
  }
  std::printf("%s", timer.table(wall, updates, 1e3, "part (ms an update)", std::string(21, ' ')).c_str());
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  int updates = 6;
  std::vector<std::string> modes{"rltsc", "rltsc_no_tsc", "curl", "sac_state"};
  std::vector<int> batches{128, 512};
  bool sections = false;
  ResolvedConfig base;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string arg = argv[i];
      const auto eq = arg.find('=');
      const std::string key = arg.substr(0, eq), value = arg.substr(eq + 1);
      if (key == "updates")
        updates = std::stoi(value);
      else if (key == "modes")
        modes = split(value);
      else if (key == "sections") {
        if (value != "0" && value != "1")
          throw std::invalid_argument("sections: 0 or 1, got '" + value + "'");
        sections = value == "1";
      } else if (key == "batches") {
        batches.clear();
        for (auto& b : split(value)) batches.push_back(std::stoi(b));
      } else
        apply_setting(base, key, value);
    }
    prepare_training_process(base.agent);
    const torch::Device device(base.agent.device);
    // The reference products use every thread (BLAS included), whatever the
    // updates are given.
    auto measure_products = [&] {
      set_blas_threads(base.agent.threads);
      const std::pair<double, double> rates{matmul_gflops(torch::kFloat, device),
                                            matmul_gflops(torch::kBFloat16, device)};
      set_blas_threads(base.agent.blas_threads);
      return rates;
    };
    std::pair<double, double> products = measure_products();
    if (device.is_cuda()) {
      std::printf("device %s, 8192^3 products: fp32 %.1f GFLOP/s, bf16 %.1f GFLOP/s\n",
                  base.agent.device.c_str(), products.first, products.second);
    } else {
      std::printf(
          "threads %d (BLAS %d in updates, the core's loops %d), 2048^3 products on %d threads: sgemm %.1f "
          "GFLOP/s, bf16 %.1f GFLOP/s\n",
          torch::get_num_threads(), base.agent.blas_threads, core_parallel_threads(), base.agent.threads,
          products.first, products.second);
    }
    std::printf("%-13s %6s %11s %12s %9s %9s %9s %8s\n", "mode", "batch", "updates/s", "GFLOP/update",
                "GFLOP/s", "vs sgemm", "vs bf16", "warm-up");
    for (const std::string& mode : modes) {
      for (int batch_size : batches) {
        AgentConfig config = base.agent;
        config.mode = mode;
        config.batch_size = batch_size;
        ObservationSpec spec{1, 5, 9, 84, 84};
        Learner learner(config, spec, 1);
        const Batch batch = random_batch(spec, batch_size, config.pixels());
        const int warm_ups = warm_up(learner, batch);
        synchronize(device);
        const auto start = Clock::now();
        for (int i = 0; i < updates; ++i) learner.update(batch);
        synchronize(device);
        const double rate = updates / seconds_since(start);
        const double gflop = update_flops(learner, config, spec) * batch_size / 1e9;
        // Against the products' mean just before and just after these updates: the
        // machine's pace drifts within a run.
        const std::pair<double, double> before = products;
        products = measure_products();
        const double sgemm = (before.first + products.first) / 2,
                     bf16 = (before.second + products.second) / 2;
        std::printf("%-13s %6d %11.2f %12.1f %9.1f %9.3f %9.3f %8d\n", mode.c_str(), batch_size, rate, gflop,
                    gflop * rate, gflop * rate / sgemm, gflop * rate / bf16, warm_ups);
        std::fflush(stdout);
        if (sections) print_sections(learner, batch, updates, device);
        if (batch_size == batches.front() && !device.is_cuda()) {
          int64_t values = 0;
          const auto [torch_ms, fused_ms] = adam_ms_per_update(stepped_parameters(learner, config), values);
          std::printf(
              "%-13s %6s Adam steps an update (%.1f M values): torch's %.1f ms, FusedAdam %.1f ms (%.2fx)\n",
              "", "", values / 1e6, torch_ms, fused_ms, torch_ms / fused_ms);
          if (config.pixels() && conv_weight_grad_runs_here()) {
            const auto [onednn_ms, own_ms] =
                weight_grad_ms(*learner.student_encoder, batch_size, spec.channels, spec.height, spec.width);
            if (own_ms > 0) {
              const size_t convolutions = learner.student_encoder->convs->size() + 1;
              std::printf(
                  "%-13s %6s conv weight gradients of one encoder backward (%zu convolutions): "
                  "torch's %.1f ms, conv_weight_grad %.1f ms (%.2fx)\n",
                  "", "", convolutions, onednn_ms, own_ms, onednn_ms / own_ms);
            }
          }
          std::fflush(stdout);
        }
      }
    }
  } catch (const std::exception& error) {
    std::fprintf(stderr, "rltsc_learner_bench: %s\n", error.what());
    return 1;
  }
  return 0;
}
