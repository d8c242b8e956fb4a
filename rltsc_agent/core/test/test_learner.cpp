#include <gtest/gtest.h>

#include <dlfcn.h>

#include <fstream>

#include "rltsc_agent/learner.h"

namespace rltsc_agent {
namespace {

constexpr int kBatch = 6;

AgentConfig tiny(const std::string& mode) {
  AgentConfig c;
  c.mode = mode;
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
  for (size_t i = 0; i < a.size(); ++i) if (!torch::equal(a[i], b[i])) return false;
  return true;
}

TEST(Learner, TscTargetMatchesTheSpecInDoublePrecision) {
  Learner learner(tiny("rltsc"), tiny_spec(), 1);
  const auto views = learner.augment(tiny_batch(2));
  const auto state = learner.generator().get_state();
  const torch::Tensor y = learner.critic_target(views);
  // Replay the same policy noise and recompute y = r + g d (min_j V'_j - a log pi).
  learner.generator().set_state(state);
  torch::NoGradGuard no_grad;
  const auto noise = torch::randn({kBatch, 2}, learner.generator());
  const auto fs = learner.student_encoder->forward(views.next_obs_student);
  const auto ft = learner.teacher_encoder->forward(views.next_obs_teacher);
  const auto policy = learner.actor->forward(fs, noise);
  auto [s1, s2] = learner.critic_target_net->forward(fs, policy.action);
  auto [t1, t2] = learner.critic_target_net->forward(ft, policy.action);
  const auto d = [](const torch::Tensor& t) { return t.to(torch::kDouble); };
  const auto v1 = 0.5 * (d(s1) + d(t1)), v2 = 0.5 * (d(s2) + d(t2));
  const double alpha = learner.alpha().item<double>();
  const auto expected = d(views.reward) + 0.99 * d(views.discount) *
                                              (torch::min(v1, v2) - alpha * d(policy.log_prob));
  EXPECT_TRUE(torch::allclose(d(y), expected, 1e-5, 1e-6));
  EXPECT_NEAR(alpha, 0.1, 1e-7);  // init temperature
}

TEST(Learner, TimeLimitBootstrapsTerminationDoesNot) {
  Learner learner(tiny("sac_state"), tiny_spec(), 1);
  const Batch terminal = tiny_batch(3, 0.0);
  const auto views = learner.augment(terminal);
  EXPECT_TRUE(torch::allclose(learner.critic_target(views), views.reward));  // y = r
  const auto bootstrapped = learner.augment(tiny_batch(3, 1.0));
  EXPECT_FALSE(torch::allclose(learner.critic_target(bootstrapped), bootstrapped.reward));
}

TEST(Learner, TscEstimateAveragesStudentAndTeacherForBothTwins) {
  Learner learner(tiny("rltsc"), tiny_spec(), 4);
  const auto views = learner.augment(tiny_batch(5));
  const auto h = learner.encode(views);
  const auto [q1, q2] = learner.critic_estimates(h, views.action);
  const auto [s1, s2] = learner.critic->forward(h.student, views.action);
  const auto [t1, t2] = learner.critic->forward(h.teacher, views.action);
  EXPECT_TRUE(torch::allclose(q1, 0.5 * (s1 + t1)));
  EXPECT_TRUE(torch::allclose(q2, 0.5 * (s2 + t2)));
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
  for (const auto& p : learner.student_encoder->parameters()) student_grad += p.grad().abs().sum().item<double>();
  EXPECT_GT(student_grad, 0.0);
  if (GetParam()) EXPECT_GT(teacher_grad, 0.0); else EXPECT_EQ(teacher_grad, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Switch, TeacherGrad, ::testing::Bool());

TEST(Learner, TargetsFollowTheEmaFormula) {
  Learner learner(tiny("rltsc"), tiny_spec(), 8);
  learner.update(tiny_batch(9));  // update 1: no target update (every 2)
  const auto teacher = snapshot(*learner.teacher_encoder), student = snapshot(*learner.student_encoder);
  const auto target = snapshot(*learner.critic_target_net), critic = snapshot(*learner.critic);
  learner.update_targets();
  const auto teacher_after = snapshot(*learner.teacher_encoder), target_after = snapshot(*learner.critic_target_net);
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

TEST(Learner, ActorLossLeavesTheEncoderUnchanged) {
  Learner learner(tiny("rltsc"), tiny_spec(), 12);
  const auto views = learner.augment(tiny_batch(13));
  const auto h = learner.encode(views);
  const auto encoder = snapshot(*learner.student_encoder), actor = snapshot(*learner.actor);
  UpdateMetrics m;
  learner.update_actor_and_alpha(h.student.detach(), m);
  EXPECT_TRUE(same(snapshot(*learner.student_encoder), encoder));
  EXPECT_FALSE(same(snapshot(*learner.actor), actor));
  for (const auto& p : learner.student_encoder->parameters()) EXPECT_FALSE(p.grad().defined());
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

TEST(Learner, Bf16ChannelsLastUpdateStaysCloseToFp32) {
  AgentConfig fast = tiny("rltsc");
  fast.bf16 = fast.channels_last = "true";
  Learner reference(tiny("rltsc"), tiny_spec(), 21), low(fast, tiny_spec(), 21);
  for (int i = 0; i < 2; ++i) {
    const Batch batch = tiny_batch(30 + i);
    const UpdateMetrics a = reference.update(batch), b = low.update(batch);
    EXPECT_TRUE(std::isfinite(b.critic_loss) && std::isfinite(b.contrastive_loss));
    EXPECT_NEAR(b.critic_loss, a.critic_loss, 0.05 * std::abs(a.critic_loss) + 1e-3) << "update " << i;
    EXPECT_NEAR(b.contrastive_loss, a.contrastive_loss, 0.05 * std::abs(a.contrastive_loss)) << "update " << i;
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

// fp32, and bf16 with channels-last weights (whose layout must survive a save).
class Resume : public ::testing::TestWithParam<bool> {};

TEST_P(Resume, ResumeEqualsUninterruptedRun) {
  AgentConfig config = tiny("rltsc");
  config.bf16 = config.channels_last = GetParam() ? "true" : "false";
  const std::string path = ::testing::TempDir() + "/learner_" + std::to_string(GetParam()) + ".pt";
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

INSTANTIATE_TEST_SUITE_P(Learner, Resume, ::testing::Values(false, true),
                         [](const auto& info) { return info.param ? "Bf16ChannelsLast" : "Fp32"; });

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

}  // namespace
}  // namespace rltsc_agent
