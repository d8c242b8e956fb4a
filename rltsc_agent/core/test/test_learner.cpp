#include <dlfcn.h>
#include <gtest/gtest.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <tuple>

#include "rltsc_agent/learner.h"
#include "rltsc_agent/optimizer.h"
#include "rltsc_agent/update_sections.h"

namespace rltsc_agent {
namespace {

constexpr int kBatch = 6;

// RLTSC_TEST_DEVICE=cuda runs these on a GPU (tools/gpu_check.sh); cpu otherwise.
std::string test_device() {
  const char* device = std::getenv("RLTSC_TEST_DEVICE");
  return device != nullptr && *device != '\0' ? device : "cpu";
}

// A draw from the learner's (CPU) generator, on the learner's device.
torch::Tensor noise_like_policy(Learner& learner) {
  return torch::randn({kBatch, 2}, learner.generator()).to(torch::Device(learner.config().device));
}

AgentConfig tiny(const std::string& mode) {
  AgentConfig c;
  c.mode = mode;
  c.device = test_device();
  c.feature_dim = 8;
  c.hidden_dim = 16;
  c.projection_dim = 6;
  c.projection_hidden = 12;
  c.residual_blocks = 1;
  c.batch_size = kBatch;
  c.replay_capacity = 100;
  c.threads = 1;
  c.bf16 = c.channels_last = "false";  // the exact checks are in fp32 on every machine
  return c;
}

ObservationSpec tiny_spec() { return ObservationSpec{2, 5, 9, 16, 16}; }

Batch tiny_batch(std::uint64_t seed, double discount = 1.0) {
  torch::manual_seed(seed);
  Batch b;
  b.obs = torch::randint(0, 256, {kBatch, 9, 16, 16}, torch::kUInt8);
  b.next_obs = torch::randint(0, 256, {kBatch, 9, 16, 16}, torch::kUInt8);
  b.state = torch::randn({kBatch, 5});
  b.next_state = torch::randn({kBatch, 5});
  b.action = torch::rand({kBatch, 2}) * 2 - 1;
  b.reward = torch::rand({kBatch, 1});
  b.discount = torch::full({kBatch, 1}, discount);
  return b;
}

std::vector<torch::Tensor> snapshot(const torch::nn::Module& module) {
  std::vector<torch::Tensor> out;
  for (const auto& p : module.parameters()) out.push_back(p.detach().clone());
  return out;
}

bool same(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  for (size_t i = 0; i < a.size(); ++i)
    if (!torch::equal(a[i], b[i])) return false;
  return true;
}

// Adds noise to every parameter, so that (for instance) a teacher no longer
// equals the student it was copied from.
void perturb(torch::nn::Module& module, std::uint64_t seed) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(seed);
  for (auto& p : module.parameters()) p.add_(0.1 * torch::randn_like(p));
}

torch::Tensor d(const torch::Tensor& t) { return t.to(torch::kDouble); }

TEST(Learner, TscTargetMatchesTheSpecInDoublePrecision) {
  Learner learner(tiny("rltsc"), tiny_spec(), 1);
  perturb(*learner.teacher_encoder, 3);  // a teacher that differs from the student
  const auto views = learner.augment(tiny_batch(2));
  const auto state = learner.generator().get_state();
  const torch::Tensor y = learner.td_target(views);
  // Replay the same policy noise and recompute y = r + g d (min_j V'_j - a log pi).
  learner.generator().set_state(state);
  torch::NoGradGuard no_grad;
  const auto noise = noise_like_policy(learner);
  const auto fs = learner.student_encoder->forward_input(views.next_obs_student);
  const auto ft = learner.teacher_encoder->forward_input(views.next_obs_teacher);
  const auto policy = learner.actor->forward(
      learner.actor_head->forward(learner.student_encoder->encode_input(views.next_obs_student).conv), noise);
  auto [s1, s2] = learner.target_critic->forward(fs, policy.action);
  auto [t1, t2] = learner.target_critic->forward(ft, policy.action);
  const auto v1 = 0.5 * (d(s1) + d(t1)), v2 = 0.5 * (d(s2) + d(t2));
  const double alpha = learner.alpha().item<double>();
  const auto expected =
      d(views.reward) + 0.99 * d(views.discount) * (torch::min(v1, v2) - alpha * d(policy.log_prob));
  EXPECT_TRUE(torch::allclose(d(y), expected, 1e-5, 1e-6));
  EXPECT_NEAR(alpha, 0.1, 1e-7);  // init temperature
}

TEST(Learner, TimeLimitBootstrapsTerminationDoesNot) {
  Learner learner(tiny("sac_state"), tiny_spec(), 1);
  const Batch terminal = tiny_batch(3, 0.0);
  const auto views = learner.augment(terminal);
  EXPECT_TRUE(torch::allclose(learner.td_target(views), views.reward));  // y = r
  const auto bootstrapped = learner.augment(tiny_batch(3, 1.0));
  EXPECT_FALSE(torch::allclose(learner.td_target(bootstrapped), bootstrapped.reward));
}

TEST(Learner, TscEstimateAveragesStudentAndTeacherForBothTwins) {
  Learner learner(tiny("rltsc"), tiny_spec(), 4);
  perturb(*learner.teacher_encoder, 5);
  const auto views = learner.augment(tiny_batch(5));
  const auto h = learner.encode(views);
  const auto [q1, q2] = learner.critic_estimates(h, views.action);
  // From the encoders themselves: the student on o_s, the teacher on o_t.
  const auto fs = learner.student_encoder->forward_input(views.obs_student);
  const auto ft = learner.teacher_encoder->forward_input(views.obs_teacher);
  const auto [s1, s2] = learner.critic->forward(fs, views.action);
  const auto [t1, t2] = learner.critic->forward(ft, views.action);
  EXPECT_FALSE(torch::allclose(s1, t1, 1e-3, 1e-4));  // the teacher really differs
  EXPECT_TRUE(torch::allclose(q1, 0.5 * (s1 + t1)));
  EXPECT_TRUE(torch::allclose(q2, 0.5 * (s2 + t2)));
  // Student and teacher swapped (each on the other's view) is another value.
  const auto [w1, w2] =
      learner.critic->forward(learner.teacher_encoder->forward_input(views.obs_student), views.action);
  const auto [v1, v2] =
      learner.critic->forward(learner.student_encoder->forward_input(views.obs_teacher), views.action);
  EXPECT_FALSE(torch::allclose(q1, 0.5 * (w1 + v1), 1e-4, 1e-5));
}

TEST(Learner, TeacherStudentAverageIsTheMeanPerTwin) {
  const TwinQ student{torch::tensor({{1.0}, {2.0}}), torch::tensor({{-4.0}, {0.0}})};
  const TwinQ teacher{torch::tensor({{3.0}, {6.0}}), torch::tensor({{2.0}, {1.0}})};
  const TwinQ average = teacher_student_average(student, teacher);
  EXPECT_TRUE(torch::equal(average.first, torch::tensor({{2.0}, {4.0}})));
  EXPECT_TRUE(torch::equal(average.second, torch::tensor({{-1.0}, {0.5}})));
}

TEST(Learner, CriticLossIsTheSumOfTheTwinMses) {
  Learner learner(tiny("rltsc"), tiny_spec(), 40);
  perturb(*learner.teacher_encoder, 41);
  const auto views = learner.augment(tiny_batch(42));
  const auto h = learner.encode(views);
  const auto state = learner.generator().get_state();
  UpdateMetrics m;
  const double loss = learner.critic_loss(h, views, m).item<double>();
  learner.generator().set_state(state);  // the same policy noise in y
  torch::NoGradGuard no_grad;
  const auto y = d(learner.td_target(views));
  const auto [q1, q2] = learner.critic_estimates(h, views.action);
  const double expected = (d(q1) - y).pow(2).mean().item<double>() + (d(q2) - y).pow(2).mean().item<double>();
  EXPECT_NEAR(loss, expected, 1e-5 * std::abs(expected) + 1e-7);
  EXPECT_DOUBLE_EQ(m.critic_loss, loss);
  // One twin alone is not the loss: both count.
  EXPECT_GT(std::abs(loss - (d(q1) - y).pow(2).mean().item<double>()), 1e-6);
}

TEST(Learner, ActorAndTemperatureLossesMatchTheirFormulas) {
  for (const std::string mode : {"rltsc", "sac_state"}) {
    Learner learner(tiny(mode), tiny_spec(), 43);
    const auto views = learner.augment(tiny_batch(44));
    const auto h = learner.encode(views);
    const auto state = learner.generator().get_state();
    const double log_alpha_before = learner.alpha().log().item<double>();
    const double alpha = learner.alpha().item<double>();
    // By hand, in double, before anything steps: the same noise, the policy
    // on its input, the critic on the critic's feature of the same observation.
    torch::Tensor log_pi, min_q;
    {
      torch::NoGradGuard no_grad;
      learner.generator().set_state(state);
      const auto noise = noise_like_policy(learner);
      const auto policy = learner.actor->forward(learner.policy_input(h), noise);
      const auto [q1, q2] = learner.critic->forward(h.student, policy.action);
      log_pi = d(policy.log_prob);
      min_q = torch::min(d(q1), d(q2));
    }
    learner.generator().set_state(state);
    UpdateMetrics m;
    learner.update_actor_and_alpha(h, m);
    const double target_entropy = -2.0;  // -|A|
    const double actor_loss = (alpha * log_pi - min_q).mean().item<double>();
    const double alpha_loss = (alpha * (-log_pi - target_entropy)).mean().item<double>();
    EXPECT_NEAR(m.actor_loss, actor_loss, 1e-5 * std::abs(actor_loss) + 1e-6) << mode;
    EXPECT_NEAR(m.alpha_loss, alpha_loss, 1e-5 * std::abs(alpha_loss) + 1e-7) << mode;
    // Entropy above its target lowers alpha, below raises it (Adam's first
    // step moves against the gradient's sign).
    const double entropy_gap = (-log_pi - target_entropy).mean().item<double>();
    const double step = learner.alpha().log().item<double>() - log_alpha_before;
    EXPECT_LT(step * entropy_gap, 0.0) << mode << ": gap " << entropy_gap << ", step " << step;
  }
}

class TeacherGrad : public ::testing::TestWithParam<bool> {};

TEST_P(TeacherGrad, TeacherGetsTdGradientIffSwitchOn) {
  AgentConfig config = tiny("rltsc");
  config.tsc_teacher_grad = GetParam();
  Learner learner(config, tiny_spec(), 6);
  const auto views = learner.augment(tiny_batch(7));
  const auto h = learner.encode(views);
  UpdateMetrics m;
  learner.critic_loss(h, views, m).backward();
  double teacher_grad = 0, student_grad = 0;
  for (const auto& p : learner.teacher_encoder->parameters()) {
    if (p.grad().defined()) teacher_grad += p.grad().abs().sum().item<double>();
  }
  for (const auto& p : learner.student_encoder->parameters())
    student_grad += p.grad().abs().sum().item<double>();
  EXPECT_GT(student_grad, 0.0);
  if (GetParam())
    EXPECT_GT(teacher_grad, 0.0);
  else
    EXPECT_EQ(teacher_grad, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Switch, TeacherGrad, ::testing::Bool());

TEST(Learner, TargetsFollowTheEmaFormula) {
  Learner learner(tiny("rltsc"), tiny_spec(), 8);
  learner.update(tiny_batch(9));  // update 1: no target update (every 2)
  const auto teacher = snapshot(*learner.teacher_encoder), student = snapshot(*learner.student_encoder);
  const auto target = snapshot(*learner.target_critic), critic = snapshot(*learner.critic);
  learner.update_targets();
  const auto teacher_after = snapshot(*learner.teacher_encoder),
             target_after = snapshot(*learner.target_critic);
  for (size_t i = 0; i < teacher.size(); ++i) {
    EXPECT_TRUE(torch::allclose(teacher_after[i], 0.95 * teacher[i] + 0.05 * student[i], 1e-6, 1e-7));
  }
  for (size_t i = 0; i < target.size(); ++i) {
    EXPECT_TRUE(torch::allclose(target_after[i], 0.99 * target[i] + 0.01 * critic[i], 1e-6, 1e-7));
  }
}

TEST(Learner, InfoNceIsCrossEntropyWithDiagonalLabels) {
  Learner learner(tiny("rltsc"), tiny_spec(), 10);
  const auto views = learner.augment(tiny_batch(11));
  const auto h = learner.encode(views);
  UpdateMetrics m;
  const auto loss = learner.contrastive_loss(h, m);
  torch::NoGradGuard no_grad;
  const auto q = learner.prediction->forward(learner.projection->forward(h.student)).to(torch::kDouble);
  const auto k = learner.teacher_projection->forward(h.teacher).to(torch::kDouble);
  const auto logits = q.mm(learner.bilinear_w.to(torch::kDouble).mm(k.t()));
  double expected = 0;
  for (int i = 0; i < kBatch; ++i) {
    expected += (-logits[i][i] + logits[i].exp().sum().log()).item<double>() / kBatch;
  }
  EXPECT_NEAR(loss.item<double>(), expected, 1e-5);
}

TEST(Learner, OwnActorHeadTrainsTheHeadAndNoConvolution) {
  Learner learner(tiny("rltsc"), tiny_spec(), 12);
  ASSERT_TRUE(learner.actor_head);
  EXPECT_EQ(learner.actor_head->fc->weight.size(1), learner.student_encoder->flat_dim);
  const auto views = learner.augment(tiny_batch(13));
  const auto h = learner.encode(views);
  const auto encoder = snapshot(*learner.student_encoder), actor = snapshot(*learner.actor);
  const auto head = snapshot(*learner.actor_head);
  UpdateMetrics m;
  learner.update_actor_and_alpha(h, m);
  EXPECT_TRUE(same(snapshot(*learner.student_encoder), encoder));
  EXPECT_FALSE(same(snapshot(*learner.actor), actor));
  EXPECT_FALSE(same(snapshot(*learner.actor_head), head));
  for (const auto& p : learner.student_encoder->parameters()) EXPECT_FALSE(p.grad().defined());
  // Acting reads the head: it is the actor's input.
  EXPECT_TRUE(
      torch::allclose(learner.policy_features(tiny_batch(1).obs),
                      learner.actor_head->forward(learner.student_encoder->encode(tiny_batch(1).obs).conv)));
}

TEST(Learner, SharedActorHeadReadsTheCriticFeature) {
  AgentConfig config = tiny("rltsc");
  config.actor_head = "shared";
  Learner learner(config, tiny_spec(), 12);
  EXPECT_FALSE(learner.actor_head);
  const auto views = learner.augment(tiny_batch(13));
  const auto h = learner.encode(views);
  EXPECT_TRUE(torch::equal(learner.policy_input(h), h.student));
  const auto encoder = snapshot(*learner.student_encoder);
  UpdateMetrics m;
  learner.update_actor_and_alpha(h, m);
  EXPECT_TRUE(same(snapshot(*learner.student_encoder), encoder));
}

TEST(Learner, SeparateStepsGiveInfoNceItsOwnAdam) {
  Learner learner(tiny("rltsc"), tiny_spec(), 50);
  ASSERT_NE(learner.contrastive_optimizer(), nullptr);
  const auto views = learner.augment(tiny_batch(51));
  const auto h = learner.encode(views);
  UpdateMetrics m;
  const auto encoder = snapshot(*learner.student_encoder), critic = snapshot(*learner.critic);
  learner.step_representation(torch::Tensor(), learner.contrastive_loss(h, m));  // InfoNCE only
  EXPECT_EQ(learner.critic_optimizer().state().size(), 0u);
  EXPECT_EQ(learner.contrastive_optimizer()->state().size(),
            learner.contrastive_optimizer()->param_groups()[0].params().size());
  EXPECT_FALSE(same(snapshot(*learner.student_encoder), encoder));  // the encoder is stepped by InfoNCE
  EXPECT_TRUE(same(snapshot(*learner.critic), critic));
}

bool holds_state_for(const torch::optim::Optimizer& optimizer, const torch::Tensor& parameter) {
  return adam_state(optimizer, parameter) != nullptr;
}

TEST(Learner, SeparateStepsStepTheStudentEncoderWithBoth) {
  Learner learner(tiny("rltsc"), tiny_spec(), 52);
  learner.update(tiny_batch(53));
  const torch::Tensor stem = learner.student_encoder->stem->weight;
  EXPECT_TRUE(holds_state_for(learner.critic_optimizer(), stem));
  EXPECT_TRUE(holds_state_for(*learner.contrastive_optimizer(), stem));
  EXPECT_FALSE(holds_state_for(learner.critic_optimizer(), learner.bilinear_w));
  EXPECT_FALSE(holds_state_for(*learner.contrastive_optimizer(),
                               learner.critic->q1[0]->as<torch::nn::Linear>()->weight));
}

TEST(Learner, AdamTakesEveryEncoderParameterInOnePass) {
  // The encoders' weights are channels-last: the gradients both losses give them
  // must be laid out alike, or FusedAdam steps them in tensor ops (correct, slower).
  if (test_device() != "cpu") GTEST_SKIP() << "the single pass is the CPU's";
  AgentConfig config = tiny("rltsc");
  config.channels_last = "true";
  Learner learner(config, tiny_spec(), 56);
  learner.update(tiny_batch(57));  // the moments exist from here on
  const auto* critic = dynamic_cast<const FusedAdam*>(&learner.critic_optimizer());
  ASSERT_NE(critic, nullptr);
  ASSERT_NE(dynamic_cast<const FusedAdam*>(learner.contrastive_optimizer()), nullptr);
  const auto views = learner.augment(tiny_batch(58));
  const auto h = learner.encode(views);
  UpdateMetrics m;
  const torch::Tensor td_loss = learner.critic_loss(h, views, m), nce_loss = learner.contrastive_loss(h, m);
  // InfoNCE's gradients, taken as step_representation takes them.
  const std::vector<torch::Tensor> student = learner.student_encoder->parameters();
  const auto nce_grads = torch::autograd::grad({nce_loss}, student, {}, true, false, true);
  int channels_last = 0;
  for (size_t i = 0; i < student.size(); ++i) {
    ASSERT_TRUE(nce_grads[i].defined());
    EXPECT_EQ(nce_grads[i].strides(), student[i].strides()) << student[i].sizes();
    if (student[i].dim() == 4 && !student[i].is_contiguous()) ++channels_last;
  }
  EXPECT_EQ(channels_last, 3);  // the stem and the residual block's two convolutions
  td_loss.backward();
  int with_gradient = 0;
  for (const torch::Tensor& parameter : critic->param_groups()[0].params()) {
    with_gradient += parameter.grad().defined();
    EXPECT_TRUE(critic->takes_in_one_pass(parameter)) << parameter.sizes();
  }
  EXPECT_EQ(with_gradient, static_cast<int>(critic->param_groups()[0].params().size()));
}

TEST(Learner, JointStepIsOneAdamOnTheSum) {
  AgentConfig config = tiny("rltsc");
  config.contrastive_step = "joint";
  Learner learner(config, tiny_spec(), 54);
  EXPECT_EQ(learner.contrastive_optimizer(), nullptr);
  learner.update(tiny_batch(55));
  EXPECT_TRUE(holds_state_for(learner.critic_optimizer(), learner.bilinear_w));
  EXPECT_TRUE(holds_state_for(learner.critic_optimizer(), learner.student_encoder->stem->weight));
}

TEST(Learner, CurlTargetReadsTheEmaKeyEncoder) {
  Learner learner(tiny("curl"), tiny_spec(), 56);
  perturb(*learner.teacher_encoder, 57);  // the key encoder, no longer equal to the student
  const auto views = learner.augment(tiny_batch(58));
  const auto state = learner.generator().get_state();
  const torch::Tensor y = learner.td_target(views);
  learner.generator().set_state(state);
  torch::NoGradGuard no_grad;
  const auto noise = noise_like_policy(learner);
  const auto policy = learner.actor->forward(
      learner.actor_head->forward(learner.student_encoder->encode_input(views.next_obs_student).conv), noise);
  const auto key = learner.teacher_encoder->forward_input(views.next_obs_student);
  auto [k1, k2] = learner.target_critic->forward(key, policy.action);
  const double alpha = learner.alpha().item<double>();
  const auto expected =
      d(views.reward) + 0.99 * d(views.discount) * (torch::min(d(k1), d(k2)) - alpha * d(policy.log_prob));
  EXPECT_TRUE(torch::allclose(d(y), expected, 1e-5, 1e-6));
  const auto student = learner.student_encoder->forward_input(views.next_obs_student);
  auto [s1, s2] = learner.target_critic->forward(student, policy.action);
  const auto with_student =
      d(views.reward) + 0.99 * d(views.discount) * (torch::min(d(s1), d(s2)) - alpha * d(policy.log_prob));
  EXPECT_FALSE(torch::allclose(d(y), with_student, 1e-5, 1e-6));
  EXPECT_FALSE(learner.student_target_encoder);
}

TEST(Learner, EveryModeUpdatesWithFiniteLosses) {
  for (const std::string mode : {"curl", "rltsc_no_tsc", "rltsc", "sac_state"}) {
    Learner learner(tiny(mode), tiny_spec(), 14);
    UpdateMetrics m;
    for (int i = 0; i < 2; ++i) m = learner.update(tiny_batch(15 + i));
    EXPECT_TRUE(std::isfinite(m.critic_loss)) << mode;
    EXPECT_TRUE(m.actor_updated) << mode;
    EXPECT_EQ(m.contrastive_loss != 0, mode != "sac_state") << mode;
    const auto action = learner.act(mode == "sac_state" ? torch::randn({5}) : tiny_batch(1).obs[0], true);
    EXPECT_EQ(action.size(), 2u);
  }
}

// update_order=curl keeps a third Adam (CURL's encoder_optimizer): a
// checkpoint carries it, so a resumed learner takes the very next update
// the uninterrupted one takes.
TEST(Learner, CurlsOrderResumesWithItsSecondInfoNceAdam) {
  AgentConfig curl = tiny("curl");
  curl.update_order = "curl";
  curl.log_prob_squash = "curl";
  Learner learner(curl, tiny_spec(), 71);
  UpdateMetrics first = learner.update(tiny_batch(72));
  EXPECT_TRUE(first.actor_updated);  // CURL's first update at its even step runs the actor too
  EXPECT_FALSE(learner.update(tiny_batch(73)).actor_updated);
  const std::string path = ::testing::TempDir() + "/curl_order.pt";
  learner.save(path);
  Learner resumed(curl, tiny_spec(), 0);
  resumed.load(path);
  ASSERT_EQ(resumed.optimizers().size(), 5u);  // critic, contrastive, curl_encoder, actor, alpha
  const Batch batch = tiny_batch(74);
  const UpdateMetrics a = learner.update(batch), b = resumed.update(batch);
  EXPECT_EQ(a.critic_loss, b.critic_loss);
  EXPECT_EQ(a.contrastive_loss, b.contrastive_loss);
  const auto after = learner.named_parameters(), resumed_after = resumed.named_parameters();
  for (const auto& [name, value] : after) EXPECT_TRUE(torch::equal(value, resumed_after.at(name))) << name;
}

// With the weight gradients from the core's loop (auto, where this CPU runs
// it) and from oneDNN's.
TEST(Learner, Bf16ChannelsLastUpdateStaysCloseToFp32) {
  for (const std::string own : {"auto", "false"}) {
    SCOPED_TRACE("conv_weight_grad=" + own);
    AgentConfig fast = tiny("rltsc");
    fast.bf16 = fast.channels_last = "true";
    fast.conv_weight_grad = own;
    Learner reference(tiny("rltsc"), tiny_spec(), 21), low(fast, tiny_spec(), 21);
    EXPECT_EQ(low.student_encoder->own_weight_gradients, fast.use_conv_weight_grad());
    EXPECT_EQ(low.teacher_encoder->own_weight_gradients, fast.use_conv_weight_grad());
    for (int i = 0; i < 2; ++i) {
      const Batch batch = tiny_batch(30 + i);
      const UpdateMetrics a = reference.update(batch), b = low.update(batch);
      EXPECT_TRUE(std::isfinite(b.critic_loss) && std::isfinite(b.contrastive_loss));
      EXPECT_NEAR(b.critic_loss, a.critic_loss, 0.05 * std::abs(a.critic_loss) + 1e-3) << "update " << i;
      EXPECT_NEAR(b.contrastive_loss, a.contrastive_loss, 0.05 * std::abs(a.contrastive_loss))
          << "update " << i;
    }
  }
}

// The State-SAC control runs of the evidence set bf16_mlp=true explicitly.
TEST(Learner, StateSacBf16MlpUpdateStaysCloseToFp32) {
  AgentConfig fast = tiny("sac_state");
  fast.bf16_mlp = "true";
  if (fast.device != "cpu") GTEST_SKIP() << "bf16_mlp is a CPU switch";
  ASSERT_TRUE(fast.use_bf16_mlp());
  Learner reference(tiny("sac_state"), tiny_spec(), 23), low(fast, tiny_spec(), 23);
  {
    // The same initial weights, another computation: bf16 rounding shows in
    // the critic's output, within bf16's precision.
    torch::NoGradGuard no_grad;
    const torch::Tensor state = torch::randn({4, 5}), action = torch::zeros({4, 2});
    const torch::Tensor q_fp32 = reference.critic->forward(state, action).first;
    const torch::Tensor q_bf16 = low.critic->forward(state, action).first;
    EXPECT_FALSE(torch::equal(q_fp32, q_bf16));
    EXPECT_TRUE(torch::allclose(q_fp32, q_bf16, 0.05, 0.02));
  }
  for (int i = 0; i < 4; ++i) {
    const Batch batch = tiny_batch(40 + i);
    const UpdateMetrics a = reference.update(batch), b = low.update(batch);
    EXPECT_NEAR(b.critic_loss, a.critic_loss, 0.05 * std::abs(a.critic_loss) + 1e-3) << "update " << i;
    EXPECT_NEAR(b.q_mean, a.q_mean, 0.05 * std::abs(a.q_mean) + 1e-2) << "update " << i;
    ASSERT_EQ(b.actor_updated, a.actor_updated);
    if (a.actor_updated) {
      EXPECT_NEAR(b.actor_loss, a.actor_loss, 0.05 * std::abs(a.actor_loss) + 1e-2) << "update " << i;
    }
  }
}

TEST(Learner, CudaWithoutCudaIsAClearError) {
  if (torch::cuda::is_available()) GTEST_SKIP() << "a GPU is here";
  AgentConfig config = tiny("rltsc");
  config.device = "cuda";
  try {
    Learner learner(config, tiny_spec(), 1);
    FAIL() << "built a learner on a missing GPU";
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("device 'cuda'"), std::string::npos) << error.what();
  }
}

TEST(Learner, BlasThreadsReachOpenBlasPool) {
  using GetThreads = int (*)();
  auto* get = reinterpret_cast<GetThreads>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
  if (get == nullptr) {
    EXPECT_FALSE(set_blas_threads(1));
    GTEST_SKIP() << "libtorch's BLAS is not OpenBLAS here";
  }
  const int before = get();
  ASSERT_TRUE(set_blas_threads(1));
  EXPECT_EQ(get(), 1);
  ASSERT_TRUE(set_blas_threads(2));
  EXPECT_EQ(get(), 2);
  set_blas_threads(before);
}

TEST(Learner, CurlModeUsesPlainEncoderAndNoHeads) {
  Learner learner(tiny("curl"), tiny_spec(), 16);
  EXPECT_TRUE(learner.student_encoder->curl_layout);
  EXPECT_FALSE(learner.projection);
  EXPECT_EQ(learner.bilinear_w.size(0), 8);  // W on the features
}

// fp32, and bf16 with channels-last weights (whose layout must survive a
// save); CURL's switches and the earlier ones (shared head, joint step).
struct ResumeCase {
  const char* name;
  bool bf16;
  const char* actor_head;
  const char* contrastive_step;
};
class Resume : public ::testing::TestWithParam<ResumeCase> {};

TEST_P(Resume, ResumeEqualsUninterruptedRun) {
  AgentConfig config = tiny("rltsc");
  config.bf16 = config.channels_last = GetParam().bf16 ? "true" : "false";
  config.actor_head = GetParam().actor_head;
  config.contrastive_step = GetParam().contrastive_step;
  const std::string path = ::testing::TempDir() + "/learner_" + GetParam().name + ".pt";
  Learner first(config, tiny_spec(), 17);
  for (int i = 0; i < 3; ++i) first.update(tiny_batch(100 + i));
  first.save(path);
  std::vector<double> uninterrupted;
  for (int i = 3; i < 6; ++i) uninterrupted.push_back(first.update(tiny_batch(100 + i)).critic_loss);

  Learner resumed(config, tiny_spec(), 999);
  resumed.load(path);
  EXPECT_EQ(resumed.update_count(), 3);
  for (int i = 3; i < 6; ++i) {
    EXPECT_EQ(resumed.update(tiny_batch(100 + i)).critic_loss, uninterrupted[i - 3]) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Learner, Resume,
                         ::testing::Values(ResumeCase{"Fp32", false, "own", "separate"},
                                           ResumeCase{"Bf16ChannelsLast", true, "own", "separate"},
                                           ResumeCase{"SharedHeadJointStep", false, "shared", "joint"}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(Learner, CheckpointOfOtherSwitchesIsRefused) {
  const std::string path = ::testing::TempDir() + "/own_separate.pt";
  Learner own(tiny("rltsc"), tiny_spec(), 60);
  own.save(path);
  AgentConfig shared = tiny("rltsc");
  shared.actor_head = "shared";
  Learner other(shared, tiny_spec(), 61);
  try {
    other.load(path);
    FAIL() << "loaded an own-head checkpoint into a shared-head learner";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("actor_head=own"), std::string::npos) << e.what();
  }
}

// A state policy trained in process (no images) runs against a simulator
// node (which renders): the image size is no part of a state learner.
// A pixel learner's still is.
TEST(Learner, StateCheckpointFitsAnyImageSizePixelCheckpointOnlyItsOwn) {
  const std::string state_path = ::testing::TempDir() + "/state_no_images.pt";
  ObservationSpec no_images = tiny_spec();
  no_images.height = no_images.width = 0;
  Learner trained(tiny("sac_state"), no_images, 70);
  trained.save(state_path);
  Learner deployed(tiny("sac_state"), tiny_spec(), 71);
  EXPECT_NO_THROW(deployed.load(state_path));
  EXPECT_TRUE(same(snapshot(*deployed.actor), snapshot(*trained.actor)));
  AgentConfig wider = tiny("sac_state");
  wider.hidden_dim *= 2;
  EXPECT_THROW(Learner(wider, tiny_spec(), 72).load(state_path),
               std::runtime_error);  // other shapes still refused

  const std::string pixel_path = ::testing::TempDir() + "/pixels_own_size.pt";
  Learner pixels(tiny("rltsc"), tiny_spec(), 73);
  pixels.save(pixel_path);
  ObservationSpec larger = tiny_spec();
  larger.height += 4;
  larger.width += 4;
  EXPECT_THROW(Learner(tiny("rltsc"), larger, 74).load(pixel_path), std::runtime_error);
}

TEST(Learner, MismatchedOrCorruptCheckpointIsRefusedAndNothingChanges) {
  const std::string path = ::testing::TempDir() + "/state_learner.pt";
  Learner state_learner(tiny("sac_state"), tiny_spec(), 18);
  state_learner.save(path);
  Learner pixels(tiny("rltsc"), tiny_spec(), 19);
  const auto before = snapshot(*pixels.actor);
  try {
    pixels.load(path);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("sac_state"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(same(snapshot(*pixels.actor), before));
  const std::string corrupt = ::testing::TempDir() + "/corrupt.pt";
  std::ofstream(corrupt) << "not a checkpoint";
  EXPECT_THROW(pixels.load(corrupt), std::runtime_error);
  EXPECT_THROW(pixels.load("/nonexistent/learner.pt"), std::runtime_error);
  EXPECT_TRUE(same(snapshot(*pixels.actor), before));
}

// The timer sees every part of an update once an update (the actor's and
// the targets' every second one), td_target inside critic_loss, with self
// times that are the totals less the nested parts, and parts that add up to
// no more than the updates' wall time. Updates outside a timer's life are
// not counted.
TEST(Learner, SectionTimerSeesEveryPartOfAnUpdateInItsPlace) {
  AgentConfig c = tiny("rltsc");
  c.actor_update_every = 2;
  c.target_update_every = 2;
  Learner learner(c, tiny_spec(), 1);
  const Batch batch = tiny_batch(3);
  learner.update(batch);
  std::vector<SectionTimer::Section> seen;
  double wall = 0;
  {
    SectionTimer timer;
    EXPECT_THROW(SectionTimer second, std::logic_error);
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < 4; ++i) learner.update(batch);
    wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    seen = timer.sections();
  }
  learner.update(batch);
  const std::vector<std::tuple<std::string, int, long>> expected{{"augment", 0, 4},
                                                                 {"encode", 0, 4},
                                                                 {"critic_loss", 0, 4},
                                                                 {"td_target", 1, 4},
                                                                 {"contrastive_loss", 0, 4},
                                                                 {"step_representation", 0, 4},
                                                                 {"update_actor_and_alpha", 0, 2},
                                                                 {"update_targets", 0, 2}};
  ASSERT_EQ(seen.size(), expected.size());
  double top_level = 0;
  for (size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(seen[i].name, std::get<0>(expected[i]));
    EXPECT_EQ(seen[i].depth, std::get<1>(expected[i])) << seen[i].name;
    EXPECT_EQ(seen[i].calls, std::get<2>(expected[i])) << seen[i].name;
    EXPECT_GT(seen[i].self_s, 0) << seen[i].name;
    if (seen[i].depth == 0) top_level += seen[i].total_s;
  }
  for (size_t i : {0, 1, 4, 5, 6, 7}) EXPECT_DOUBLE_EQ(seen[i].self_s, seen[i].total_s) << seen[i].name;
  EXPECT_NEAR(seen[2].self_s, seen[2].total_s - seen[3].total_s, 1e-9);
  EXPECT_DOUBLE_EQ(seen[3].self_s, seen[3].total_s);
  EXPECT_LE(top_level, wall);
  // A new timer starts from nothing.
  SectionTimer again;
  learner.update(batch);
  ASSERT_FALSE(again.sections().empty());
  EXPECT_EQ(again.sections()[0].calls, 1);
}

// Given a wait (a GPU's synchronize), the timer runs it before each reading
// of the clock: at every part's start and end.
TEST(Learner, SectionTimerWaitsBeforeEachReadingOfTheClock) {
  AgentConfig c = tiny("rltsc");
  c.actor_update_every = 2;
  c.target_update_every = 2;
  Learner learner(c, tiny_spec(), 1);
  int waits = 0;
  SectionTimer timer([&waits] { ++waits; });
  learner.update(tiny_batch(3));  // the first: no actor or target update
  long parts = 0;
  for (const SectionTimer::Section& s : timer.sections()) parts += s.calls;
  EXPECT_EQ(parts, 6);
  EXPECT_EQ(waits, 2 * parts);
}

}  // namespace
}  // namespace rltsc_agent
