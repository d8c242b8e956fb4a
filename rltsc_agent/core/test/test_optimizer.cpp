#include <gtest/gtest.h>

#include <sstream>
#include <stdexcept>

#include "rltsc_agent/optimizer.h"

using rltsc_agent::FusedAdam;
using torch::optim::Adam;
using torch::optim::AdamOptions;
using torch::optim::AdamParamState;
using torch::optim::OptimizerParamGroup;

namespace {

/// Parameters of the learner's kinds: a matrix big enough to be split
/// between threads, a bias, a scalar (log alpha), a channels-last convolution
/// weight (the encoders').
std::vector<torch::Tensor> make_parameters() {
  torch::manual_seed(5);
  return {torch::randn({300, 301}).requires_grad_(), torch::randn({7}).requires_grad_(),
          torch::full({1}, -2.3f).requires_grad_(),
          torch::randn({32, 9, 3, 3}).contiguous(torch::MemoryFormat::ChannelsLast).requires_grad_()};
}

std::vector<torch::Tensor> copies(const std::vector<torch::Tensor>& parameters) {
  std::vector<torch::Tensor> out;
  for (const torch::Tensor& p : parameters) out.push_back(p.detach().clone().requires_grad_());
  return out;
}

/// Two groups as the learner has them, the second with other lr, betas and weight decay.
std::vector<OptimizerParamGroup> groups_of(const std::vector<torch::Tensor>& p, bool amsgrad = false) {
  std::vector<OptimizerParamGroup> groups;
  groups.emplace_back(std::vector<torch::Tensor>{p[0], p[1], p[3]},
                      std::make_unique<AdamOptions>(AdamOptions(1e-3).amsgrad(amsgrad)));
  groups.emplace_back(
      std::vector<torch::Tensor>{p[2]},
      std::make_unique<AdamOptions>(AdamOptions(3e-4).betas({0.5, 0.999}).weight_decay(0.01)));
  return groups;
}

/// The same gradients into both sets; the scalar goes without one every third step.
void set_gradients(std::vector<torch::Tensor>& a, std::vector<torch::Tensor>& b, int step) {
  for (size_t i = 0; i < a.size(); ++i) {
    if (i == 2 && step % 3 == 2) {
      a[i].mutable_grad().reset();
      b[i].mutable_grad().reset();
      continue;
    }
    const torch::Tensor g = torch::randn_like(a[i]) * 0.1 * static_cast<double>(i + 1);  // a's layout
    a[i].mutable_grad() = g.clone();
    b[i].mutable_grad() = g.clone();
  }
}

void step_both(Adam& a, std::vector<torch::Tensor>& pa, Adam& b, std::vector<torch::Tensor>& pb, int steps) {
  for (int s = 0; s < steps; ++s) {
    set_gradients(pa, pb, s);
    a.step();
    b.step();
  }
}

/// A parameter's state (it must have one).
const AdamParamState& state_of(const Adam& optimizer, const torch::Tensor& p) {
  const AdamParamState* state = rltsc_agent::adam_state(optimizer, p);
  if (state == nullptr) throw std::logic_error("no Adam state for a parameter");
  return *state;
}

/// Within a few roundings of the largest value, per step.
double max_difference(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

void expect_same_run(const Adam& fused, const std::vector<torch::Tensor>& pf, const Adam& reference,
                     const std::vector<torch::Tensor>& pr, double relative) {
  ASSERT_EQ(fused.state().size(), reference.state().size());
  for (size_t i = 0; i < pf.size(); ++i) {
    const double scale = 1.0 + pr[i].abs().max().item<double>();
    EXPECT_LE(max_difference(pf[i], pr[i]), relative * scale) << "parameter " << i;
    const AdamParamState& a = state_of(fused, pf[i]);
    const AdamParamState& b = state_of(reference, pr[i]);
    EXPECT_EQ(a.step(), b.step()) << "parameter " << i;
    EXPECT_LE(max_difference(a.exp_avg(), b.exp_avg()), relative * b.exp_avg().abs().max().item<double>())
        << "parameter " << i;
    EXPECT_LE(max_difference(a.exp_avg_sq(), b.exp_avg_sq()),
              relative * b.exp_avg_sq().abs().max().item<double>())
        << "parameter " << i;
  }
}

std::string saved(const Adam& optimizer) {
  torch::serialize::OutputArchive archive;
  optimizer.save(archive);
  std::ostringstream bytes;
  archive.save_to(bytes);
  return bytes.str();
}

void load(Adam& optimizer, const std::string& bytes) {
  std::istringstream in(bytes);
  torch::serialize::InputArchive archive;
  archive.load_from(in);
  optimizer.load(archive);
}

}  // namespace

TEST(FusedAdam, StepsAsTorchsAdamDoes) {
  std::vector<torch::Tensor> pf = make_parameters(), pr = copies(pf);
  const torch::Tensor start = pf[0].detach().clone();
  FusedAdam fused(groups_of(pf), AdamOptions(1e-3));
  Adam reference(groups_of(pr), AdamOptions(1e-3));
  set_gradients(pf, pr, 0);
  for (size_t i = 0; i < pf.size(); ++i) EXPECT_TRUE(fused.takes_in_one_pass(pf[i])) << "parameter " << i;
  step_both(fused, pf, reference, pr, 30);
  // Each step moves a weight by about lr: 30 steps of 1e-3, against roundings of ~1e-7.
  EXPECT_GT(max_difference(pf[0], start), 5e-3);
  expect_same_run(fused, pf, reference, pr, 2e-6);
  EXPECT_EQ(state_of(fused, pf[2]).step(), 20);  // no gradient every third step: not stepped
}

TEST(FusedAdam, CheckpointsLoadIntoEitherAdam) {
  for (const bool fused_first : {true, false}) {
    std::vector<torch::Tensor> pa = make_parameters(), pb = copies(pa);
    std::unique_ptr<Adam> first = fused_first ? std::make_unique<FusedAdam>(groups_of(pa), AdamOptions(1e-3))
                                              : std::make_unique<Adam>(groups_of(pa), AdamOptions(1e-3));
    Adam plain_twin(groups_of(pb), AdamOptions(1e-3));  // keeps pb in step with pa until the swap
    step_both(*first, pa, plain_twin, pb, 7);
    // The other class takes over from the first's checkpoint, on parameters equal to pa.
    std::vector<torch::Tensor> pc = copies(pa);
    std::unique_ptr<Adam> second = fused_first
                                       ? std::make_unique<Adam>(groups_of(pc), AdamOptions(1e-3))
                                       : std::make_unique<FusedAdam>(groups_of(pc), AdamOptions(1e-3));
    load(*second, saved(*first));
    // Moments lost in the load would restart the bias correction: a difference of ~lr, not ~1e-7.
    step_both(*first, pa, *second, pc, 7);
    expect_same_run(*second, pc, *first, pa, 2e-6);
  }
}

TEST(FusedAdam, StepsInTensorOpsWhatThePassCannotTake) {
  // A gradient laid out otherwise than its parameter, and a double parameter:
  // stepped in tensor ops, to torch's values.
  std::vector<torch::Tensor> pf = make_parameters(), pr = copies(pf);
  pf.push_back(torch::randn({40}, torch::kDouble).requires_grad_());
  pr.push_back(pf.back().detach().clone().requires_grad_());
  FusedAdam fused(pf, AdamOptions(1e-2));
  Adam reference(pr, AdamOptions(1e-2));
  for (int s = 0; s < 5; ++s) {
    set_gradients(pf, pr, 0);
    for (auto* params : {&pf, &pr}) (*params)[3].mutable_grad() = (*params)[3].grad().contiguous();
    EXPECT_FALSE(fused.takes_in_one_pass(pf[3]));
    EXPECT_FALSE(fused.takes_in_one_pass(pf[4]));
    EXPECT_TRUE(fused.takes_in_one_pass(pf[0]));
    fused.step();
    reference.step();
  }
  EXPECT_TRUE(pf[3].is_contiguous(torch::MemoryFormat::ChannelsLast));
  expect_same_run(fused, pf, reference, pr, 2e-6);
}

TEST(FusedAdam, LeavesAmsgradToTorch) {
  // torch's own step, bit for bit
  std::vector<torch::Tensor> pf = make_parameters(), pr = copies(pf);
  FusedAdam fused(groups_of(pf, true), AdamOptions(1e-3));
  Adam reference(groups_of(pr, true), AdamOptions(1e-3));
  step_both(fused, pf, reference, pr, 5);
  for (size_t i = 0; i < pf.size(); ++i) EXPECT_TRUE(torch::equal(pf[i], pr[i])) << "parameter " << i;
}

TEST(FusedAdam, AStepCountsAsAnInPlaceWrite) {
  // Caches keyed by a weight's version (NhwcColumnsCache) must see the step.
  std::vector<torch::Tensor> pf = make_parameters(), pr = copies(pf);
  FusedAdam fused(groups_of(pf), AdamOptions(1e-3));
  Adam reference(groups_of(pr), AdamOptions(1e-3));
  set_gradients(pf, pr, 0);
  const auto before = pf[0]._version();
  fused.step();
  EXPECT_GT(pf[0]._version(), before);
}
