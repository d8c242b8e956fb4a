#include "rltsc_agent/learner.h"

#include <ATen/record_function.h>
#include <dlfcn.h>
#include <malloc.h>

#include <cmath>
#include <fstream>
#include <stdexcept>

#include "rltsc_agent/augmentation.h"
#include "rltsc_agent/optimizer.h"

namespace rltsc_agent {
namespace {

namespace nn = torch::nn;

nn::Sequential make_head(int64_t in, int64_t hidden, int64_t out) {
  return nn::Sequential(nn::Linear(in, hidden), nn::ReLU(), nn::Linear(hidden, out));
}

template <typename Net>
Net copy_of(const Net& source, Net target) {
  soft_update(*target, *source, 1.0);
  return target;
}

// A checkpoint is only loaded into a learner built with the same shapes.
std::string signature(const AgentConfig& c, const ObservationSpec& s) {
  return c.mode + " action_dim=" + std::to_string(s.action_dim) +
         " state_dim=" + std::to_string(s.state_dim) + " pixels=" + std::to_string(s.channels) + "x" +
         std::to_string(s.height) + "x" + std::to_string(s.width) +
         " feature_dim=" + std::to_string(c.feature_dim) + " hidden_dim=" + std::to_string(c.hidden_dim) +
         " blocks=" + std::to_string(c.residual_blocks) + " target_encoders=" + c.tsc_target_encoders +
         // Added later: absent from the signatures of checkpoints made before.
         (c.actor_has_own_head() ? " actor_head=own" : "") +
         (c.separate_contrastive_step() ? " contrastive_step=separate" : "");
}

// A state learner has no encoder: the image size it was built beside (0x0 in
// process, 84x84 from a rendering simulator node) does not matter to it.
std::string without_pixels(std::string signature) {
  const std::size_t start = signature.find(" pixels=");
  if (start == std::string::npos) return signature;
  return signature.erase(start, signature.find(' ', start + 1) - start);
}

void append(std::vector<torch::Tensor>& to, const std::vector<torch::Tensor>& parameters) {
  to.insert(to.end(), parameters.begin(), parameters.end());
}

}  // namespace

ObservationSpec observation_spec(const rltsc_sim::EnvironmentSpec& spec, int frame_stack) {
  ObservationSpec obs;
  obs.action_dim = spec.action_dim;
  obs.state_dim = spec.state_dim;
  obs.channels = static_cast<int64_t>(spec.image_channels) * frame_stack;
  obs.height = spec.image_height;
  obs.width = spec.image_width;
  return obs;
}

TwinQ teacher_student_average(const TwinQ& on_student, const TwinQ& on_teacher) {
  return {0.5 * (on_student.first + on_teacher.first), 0.5 * (on_student.second + on_teacher.second)};
}

// TSC's average of Q(f_s, a) and Q(f_t, a) from one critic pass over the two
// features stacked: the MLP treats rows independently, and one pass at twice
// the batch casts the weights and launches the kernels once.
TwinQ tsc_estimates(Critic& critic, const torch::Tensor& on_student, const torch::Tensor& on_teacher,
                    const torch::Tensor& action) {
  const int64_t n = on_student.size(0);
  const TwinQ both = critic->forward(torch::cat({on_student, on_teacher}), torch::cat({action, action}));
  return teacher_student_average({both.first.narrow(0, 0, n), both.second.narrow(0, 0, n)},
                                 {both.first.narrow(0, n, n), both.second.narrow(0, n, n)});
}

// Gradients set to none rather than zeroed: the next backward then stores
// each one as computed instead of adding it into a zeroed buffer.
void clear_gradients(torch::optim::Optimizer& optimizer) {
  for (auto& group : optimizer.param_groups()) {
    for (torch::Tensor& parameter : group.params()) parameter.mutable_grad().reset();
  }
}

bool set_blas_threads(int threads) {
  using SetThreads = void (*)(int);
  auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (set == nullptr) return false;
  set(threads);
  return true;
}

void prepare_training_process(const AgentConfig& config) {
  torch::set_num_threads(config.threads);
  set_blas_threads(config.blas_threads);
  mallopt(M_MMAP_MAX, 0);              // large blocks from the heap, not fresh mappings
  mallopt(M_TRIM_THRESHOLD, 1 << 30);  // and keep up to 1 GiB of freed heap
}

Learner::Learner(const AgentConfig& config, const ObservationSpec& spec, std::uint64_t seed)
    : config_(config),
      spec_(spec),
      device_(config.device),
      modules_(std::make_shared<nn::Module>("rltsc_learner")),
      generator_(at::detail::createCPUGenerator(seed)) {
  config_.validate();
  if (device_.is_cuda() && !torch::cuda::is_available()) {
    throw std::runtime_error("device '" + config.device +
                             "' asked for, but this libtorch has no CUDA or sees no GPU; "
                             "use device=cpu or a CUDA build of libtorch");
  }
  torch::manual_seed(seed);  // network initialisation
  auto& m = *modules_;
  int64_t feature_dim = spec.state_dim;
  if (config.pixels()) {
    auto make_encoder = [&] {
      Encoder e(config.curl_encoder(), spec.channels, spec.height, spec.width, config.feature_dim,
                config.residual_blocks);
      e->chunk = config.encoder_chunk;
      e->bf16 = config.use_bf16();
      e->fused_convolutions = config.use_fused_conv();
      e->own_weight_gradients = config.use_conv_weight_grad();
      initialize_weights(*e);
      if (config.use_channels_last()) e->use_channels_last();
      return e;
    };
    student_encoder = m.register_module("student_encoder", make_encoder());
    teacher_encoder = m.register_module("teacher_encoder", copy_of(student_encoder, make_encoder()));
    // curl mode's target encoder is the EMA key encoder (teacher_encoder) itself.
    if (config.tsc_target_encoders == "ema_copy" && !config.curl_encoder()) {
      student_target_encoder =
          m.register_module("student_target_encoder", copy_of(student_encoder, make_encoder()));
      teacher_target_encoder =
          m.register_module("teacher_target_encoder", copy_of(student_encoder, make_encoder()));
    }
    feature_dim = config.feature_dim;
    int64_t key_dim = feature_dim;
    if (!config.curl_encoder()) {
      key_dim = config.projection_dim;
      projection = m.register_module("projection", make_head(feature_dim, config.projection_hidden, key_dim));
      prediction = m.register_module("prediction", make_head(key_dim, config.projection_hidden, key_dim));
      initialize_weights(*projection);
      initialize_weights(*prediction);
      teacher_projection =
          m.register_module("teacher_projection",
                            copy_of(projection, make_head(feature_dim, config.projection_hidden, key_dim)));
    }
    bilinear_w = m.register_parameter("bilinear_w", torch::rand({key_dim, key_dim}));
  }
  critic = m.register_module("critic", Critic(feature_dim, spec.action_dim, config.hidden_dim));
  initialize_weights(*critic);
  target_critic = m.register_module("critic_target",
                                    copy_of(critic, Critic(feature_dim, spec.action_dim, config.hidden_dim)));
  actor = m.register_module("actor", Actor(feature_dim, spec.action_dim, config.hidden_dim,
                                           config.log_std_min, config.log_std_max));
  initialize_weights(*actor);
  critic->bf16 = target_critic->bf16 = actor->bf16 = config.use_bf16_mlp();
  actor->curl_log_prob = config.log_prob_squash == "curl";
  if (config.actor_has_own_head()) {
    actor_head = m.register_module("actor_head",
                                   FeatureHead(student_encoder->flat_dim, feature_dim, config.use_bf16()));
    initialize_weights(*actor_head);
  }
  log_alpha_ = m.register_parameter("log_alpha", torch::full({1}, std::log(config.init_temperature)));
  target_entropy_ = -static_cast<double>(spec.action_dim);
  m.to(device_);
  log_alpha_ = m.named_parameters()["log_alpha"];
  bilinear_w = config.pixels() ? m.named_parameters()["bilinear_w"] : torch::Tensor();
  build_optimizers();
}

void Learner::build_optimizers() {
  using torch::optim::AdamOptions;
  using torch::optim::OptimizerParamGroup;
  std::vector<torch::Tensor> critic_group = critic->parameters();
  std::vector<torch::Tensor> contrastive_group;
  if (config_.pixels()) {
    append(critic_group, student_encoder->parameters());
    if (config_.tsc() && config_.tsc_teacher_grad) append(critic_group, teacher_encoder->parameters());
    contrastive_group.push_back(bilinear_w);
    if (projection) {
      append(contrastive_group, projection->parameters());
      append(contrastive_group, prediction->parameters());
    }
  }
  if (config_.separate_contrastive_step()) {
    critic_opt_ = std::make_unique<FusedAdam>(critic_group, AdamOptions(config_.critic_lr));
    contrastive_parameters_ = student_encoder->parameters();  // stepped by both, as in CURL
    append(contrastive_parameters_, contrastive_group);
    contrastive_opt_ =
        std::make_unique<FusedAdam>(contrastive_parameters_, AdamOptions(config_.contrastive_lr));
    if (config_.curl_update_order()) {  // CURL's encoder_optimizer, beside its cpc_optimizer
      curl_encoder_opt_ =
          std::make_unique<FusedAdam>(student_encoder->parameters(), AdamOptions(config_.contrastive_lr));
    }
  } else {
    std::vector<OptimizerParamGroup> groups;
    groups.emplace_back(critic_group, std::make_unique<AdamOptions>(config_.critic_lr));
    if (!contrastive_group.empty()) {
      groups.emplace_back(contrastive_group, std::make_unique<AdamOptions>(config_.contrastive_lr));
    }
    critic_opt_ = std::make_unique<FusedAdam>(groups, AdamOptions(config_.critic_lr));
  }
  std::vector<torch::Tensor> actor_group = actor->parameters();
  if (actor_head) append(actor_group, actor_head->parameters());
  actor_opt_ = std::make_unique<FusedAdam>(actor_group, AdamOptions(config_.actor_lr));
  alpha_opt_ = std::make_unique<FusedAdam>(std::vector<torch::Tensor>{log_alpha_},
                                           AdamOptions(config_.alpha_lr).betas({config_.alpha_beta1, 0.999}));
}

torch::Tensor Learner::normal_noise(int64_t rows, const char* what) {
  torch::Tensor noise = torch::randn({rows, spec_.action_dim}, generator_).to(device_);
  if (on_draw) on_draw(what, noise);
  return noise;
}

EncoderOutput Learner::encode_student(const torch::Tensor& obs) {
  return encode_student_view(config_.pixels() ? student_encoder->input(obs) : obs);
}

EncoderOutput Learner::encode_student_view(const torch::Tensor& view) {
  if (!config_.pixels()) return {torch::Tensor(), view};
  return student_encoder->encode_input(view);
}

torch::Tensor Learner::policy_input(const EncoderOutput& student) {
  if (actor_head) return actor_head->forward(student.conv.detach());
  return student.feature.detach();
}

torch::Tensor Learner::policy_input(const Encodings& h) {
  return policy_input(EncoderOutput{h.student_conv, h.student});
}

AugmentedBatch Learner::augment(const Batch& batch) {
  RECORD_USER_SCOPE("augment");
  AugmentedBatch views;
  views.action = batch.action.to(device_);
  views.reward = batch.reward.to(device_);
  views.discount = batch.discount.to(device_);
  if (!config_.pixels()) {
    views.obs_student = batch.state.to(device_);
    views.next_obs_student = batch.next_state.to(device_);
    return views;
  }
  const torch::Tensor obs = batch.obs.to(device_), next = batch.next_obs.to(device_);
  const int pad = config_.aug_pad;
  const bool subpixel = config_.aug_subpixel;
  // Every encoder reads the same format: the views are written in it.
  const InputFormat format = student_encoder->input_format();
  views.obs_student = random_shift(obs, pad, subpixel, generator_, format);
  views.obs_teacher = random_shift(obs, pad, subpixel, generator_, format);
  views.next_obs_student = random_shift(next, pad, subpixel, generator_, format);
  if (config_.tsc()) views.next_obs_teacher = random_shift(next, pad, subpixel, generator_, format);
  if (on_draw) {
    on_draw("obs_student", views.obs_student);
    on_draw("obs_teacher", views.obs_teacher);
    on_draw("next_obs_student", views.next_obs_student);
    if (config_.tsc()) on_draw("next_obs_teacher", views.next_obs_teacher);
  }
  return views;
}

Learner::Encodings Learner::student_encodings(const torch::Tensor& view) {
  const EncoderOutput student = encode_student_view(view);
  Encodings h;
  h.student = student.feature;
  h.student_conv = student.conv;
  return h;
}

Learner::Encodings Learner::encode(const AugmentedBatch& views) {
  RECORD_USER_SCOPE("encode");
  Encodings h = student_encodings(views.obs_student);
  if (!config_.pixels()) return h;
  if (config_.tsc() && config_.tsc_teacher_grad) {
    h.teacher = teacher_encoder->forward_input(views.obs_teacher);
  } else {
    torch::NoGradGuard no_grad;  // the contrastive key only
    h.teacher = teacher_encoder->forward_input(views.obs_teacher);
  }
  return h;
}

torch::Tensor Learner::td_target(const AugmentedBatch& views) {
  RECORD_USER_SCOPE("td_target");
  torch::NoGradGuard no_grad;
  // a' ~ pi(. | o'_s): the actor reads the current student.
  const EncoderOutput next_student = encode_student_view(views.next_obs_student);
  const PolicyOutput next = actor->forward(policy_input(next_student),
                                           normal_noise(next_student.feature.size(0), "td_target_noise"));
  // The target critic reads o'_s through the current student, its EMA copy,
  // or in curl mode the EMA key encoder (CURL's critic_target.encoder).
  const bool ema = config_.tsc_target_encoders == "ema_copy";
  torch::Tensor next_feature = next_student.feature;
  if (config_.curl_encoder()) {
    next_feature = teacher_encoder->forward_input(views.next_obs_student);
  } else if (ema && config_.pixels()) {
    next_feature = student_target_encoder->forward_input(views.next_obs_student);
  }
  TwinQ next_value;
  if (config_.tsc()) {
    Encoder& teacher = ema ? teacher_target_encoder : teacher_encoder;
    const torch::Tensor next_teacher = teacher->forward_input(views.next_obs_teacher);
    next_value = tsc_estimates(target_critic, next_feature, next_teacher, next.action);
  } else {
    next_value = target_critic->forward(next_feature, next.action);
  }
  const torch::Tensor soft_value = torch::min(next_value.first, next_value.second) - alpha() * next.log_prob;
  return views.reward + config_.gamma * views.discount * soft_value;
}

TwinQ Learner::critic_estimates(const Encodings& h, const torch::Tensor& action) {
  if (!config_.tsc()) return critic->forward(h.student, action);
  return tsc_estimates(critic, h.student, h.teacher, action);
}

torch::Tensor Learner::critic_loss(const Encodings& h, const AugmentedBatch& views, UpdateMetrics& m) {
  RECORD_USER_SCOPE("critic_loss");
  const torch::Tensor y = td_target(views);
  const auto [q1, q2] = critic_estimates(h, views.action);
  const torch::Tensor loss = torch::mse_loss(q1, y) + torch::mse_loss(q2, y);
  m.critic_loss = loss.item<double>();
  m.q_mean = q1.mean().item<double>();
  return loss;
}

torch::Tensor Learner::contrastive_loss(const Encodings& h, UpdateMetrics& m, torch::Tensor* logits_out) {
  RECORD_USER_SCOPE("contrastive_loss");
  const bool low = config_.use_bf16_mlp();
  torch::Tensor query = h.student, key;
  {
    torch::NoGradGuard no_grad;  // the teacher side gets no gradient from this loss
    key = projection ? mlp_forward(teacher_projection, h.teacher, low) : h.teacher.detach();
  }
  if (projection) query = mlp_forward(prediction, mlp_forward(projection, query, low), low);
  torch::Tensor logits = query.mm(bilinear_w.mm(key.t()));
  logits = logits - std::get<0>(logits.max(1, true));
  if (logits_out) *logits_out = logits.detach();
  const torch::Tensor labels =
      torch::arange(logits.size(0), torch::TensorOptions().dtype(torch::kLong).device(device_));
  const torch::Tensor loss = torch::cross_entropy_loss(logits, labels);
  m.contrastive_loss = loss.item<double>();
  return loss;
}

void Learner::step_representation(const torch::Tensor& critic_loss, const torch::Tensor& contrastive_loss) {
  RECORD_USER_SCOPE("step_representation");
  if (!contrastive_opt_) {  // joint: one step on the sum
    const torch::Tensor total = !contrastive_loss.defined() ? critic_loss
                                : !critic_loss.defined()    ? contrastive_loss
                                                            : critic_loss + contrastive_loss;
    if (!total.defined()) return;
    clear_gradients(*critic_opt_);
    total.backward();
    critic_opt_->step();
    return;
  }
  // Separate: InfoNCE's gradient is taken first and set aside, so that each
  // Adam normalises its own loss's gradient (both at the same weights).
  std::vector<torch::Tensor> contrastive_grads;
  if (contrastive_loss.defined()) {
    contrastive_grads = torch::autograd::grad({contrastive_loss}, contrastive_parameters_, {},
                                              /*retain_graph=*/critic_loss.defined(),
                                              /*create_graph=*/false, /*allow_unused=*/true);
  }
  if (critic_loss.defined()) {
    clear_gradients(*critic_opt_);
    critic_loss.backward();
    critic_opt_->step();
  }
  if (contrastive_loss.defined()) {
    for (size_t i = 0; i < contrastive_parameters_.size(); ++i) {
      contrastive_parameters_[i].mutable_grad() = contrastive_grads[i];
    }
    contrastive_opt_->step();
    clear_gradients(*contrastive_opt_);  // (autograd::grad may return views of its buffers)
  }
}

Learner::PolicyLosses Learner::actor_and_alpha_losses(const Encodings& h) {
  const torch::Tensor critic_feature = h.student.detach();
  const PolicyOutput policy =
      actor->forward(policy_input(h), normal_noise(critic_feature.size(0), "actor_noise"));
  const auto [q1, q2] = critic->forward(critic_feature, policy.action);
  PolicyLosses losses;
  losses.actor = (alpha().detach() * policy.log_prob - torch::min(q1, q2)).mean();
  losses.alpha = (alpha() * (-policy.log_prob - target_entropy_).detach()).mean();
  losses.log_prob = policy.log_prob;
  losses.q1 = q1;
  losses.q2 = q2;
  return losses;
}

void Learner::update_actor_and_alpha(const Encodings& h, UpdateMetrics& m) {
  RECORD_USER_SCOPE("update_actor_and_alpha");
  const PolicyLosses losses = actor_and_alpha_losses(h);
  clear_gradients(*actor_opt_);
  // J_pi steps the actor only: its backward stops short of the critic's weights.
  losses.actor.backward({}, c10::nullopt, false, actor_opt_->param_groups()[0].params());
  actor_opt_->step();

  clear_gradients(*alpha_opt_);
  losses.alpha.backward();
  alpha_opt_->step();
  m.actor_loss = losses.actor.item<double>();
  m.alpha_loss = losses.alpha.item<double>();
  m.actor_updated = true;
}

void Learner::update_targets() {
  RECORD_USER_SCOPE("update_targets");
  soft_update(*target_critic, *critic, config_.critic_tau);
  if (!config_.pixels()) return;
  const double rate = 1.0 - config_.encoder_momentum;  // v_t <- m v_t + (1 - m) v_s
  soft_update(*teacher_encoder, *student_encoder, rate);
  if (projection) soft_update(*teacher_projection, *projection, rate);
  if (student_target_encoder) {
    soft_update(*student_target_encoder, *student_encoder, rate);
    soft_update(*teacher_target_encoder, *teacher_encoder, rate);
  }
}

// Each part below opens a RecordFunction user scope named after itself, so
// that SectionTimer (update_sections.h) can tell where an update goes.
UpdateMetrics Learner::update(const Batch& batch) {
  ++update_count_;
  if (config_.curl_update_order()) return update_in_curls_order(batch);
  UpdateMetrics m;
  const AugmentedBatch views = augment(batch);
  const Encodings h = encode(views);
  const torch::Tensor td_loss = critic_loss(h, views, m);
  const torch::Tensor nce_loss = config_.pixels() ? contrastive_loss(h, m) : torch::Tensor();
  step_representation(td_loss, nce_loss);
  if (update_count_ % config_.actor_update_every == 0) update_actor_and_alpha(h, m);
  if (update_count_ % config_.target_update_every == 0) update_targets();
  m.alpha = alpha().item<double>();
  return m;
}

void Learner::step_contrastive_as_curl(const torch::Tensor& contrastive_loss) {
  RECORD_USER_SCOPE("step_representation");
  clear_gradients(*contrastive_opt_);  // the student encoder's and W's
  contrastive_loss.backward();
  curl_encoder_opt_->step();  // CURL's encoder_optimizer: the encoder alone
  contrastive_opt_->step();   // its cpc_optimizer: W and the encoder again, on the same gradient
}

// CURL's update (curl_sac.py's update()), step for step: each part reads the
// weights the parts before it left. Its schedules run on its train.py's step
// counter, whose first update comes at step init_steps (even): the actor and
// the EMAs take part in the first update and every second one after it.
UpdateMetrics Learner::update_in_curls_order(const Batch& batch) {
  const int64_t curl_step = config_.init_random_steps + update_count_ - 1;
  UpdateMetrics m;
  const AugmentedBatch views = augment(batch);
  Encodings h;
  {
    RECORD_USER_SCOPE("encode");
    h = student_encodings(views.obs_student);
  }
  step_representation(critic_loss(h, views, m), torch::Tensor());
  if (curl_step % config_.actor_update_every == 0) {
    Encodings fresh;
    {
      torch::NoGradGuard no_grad;  // the actor's loss reads them detached
      fresh = student_encodings(views.obs_student);
    }
    update_actor_and_alpha(fresh, m);
  }
  if (curl_step % config_.target_update_every == 0) update_targets();
  step_contrastive_as_curl(contrastive_loss(encode(views), m));  // the key through the updated EMA
  m.alpha = alpha().item<double>();
  return m;
}

std::map<std::string, torch::Tensor> Learner::named_parameters() const {
  std::map<std::string, torch::Tensor> out;
  for (const auto& item : modules_->named_parameters()) out[item.key()] = item.value();
  return out;
}

std::vector<std::pair<std::string, const torch::optim::Adam*>> Learner::optimizers() const {
  std::vector<std::pair<std::string, const torch::optim::Adam*>> out{{"critic", critic_opt_.get()}};
  if (contrastive_opt_) out.emplace_back("contrastive", contrastive_opt_.get());
  if (curl_encoder_opt_) out.emplace_back("curl_encoder", curl_encoder_opt_.get());
  out.emplace_back("actor", actor_opt_.get());
  out.emplace_back("alpha", alpha_opt_.get());
  return out;
}

std::vector<float> Learner::act(const torch::Tensor& observation, bool deterministic) {
  torch::NoGradGuard no_grad;
  const torch::Tensor feature = policy_features(observation.unsqueeze(0));
  const PolicyOutput out = actor->forward(
      feature, deterministic ? torch::zeros({1, spec_.action_dim}, device_) : normal_noise(1, "act_noise"));
  const torch::Tensor action = (deterministic ? out.mean_action : out.action).to(torch::kCPU).contiguous();
  return std::vector<float>(action.data_ptr<float>(), action.data_ptr<float>() + spec_.action_dim);
}

Learner::ObservationFeatures Learner::encode_observations(const torch::Tensor& observations) {
  torch::NoGradGuard no_grad;
  const EncoderOutput student = encode_student(observations.to(device_));
  return {student.feature, policy_input(student)};
}

torch::Tensor Learner::policy_features(const torch::Tensor& observations) {
  torch::NoGradGuard no_grad;
  return policy_input(encode_student(observations.to(device_)));
}

torch::Tensor Learner::deterministic_actions(const torch::Tensor& policy_features) {
  torch::NoGradGuard no_grad;
  return actor->forward(policy_features, torch::zeros({policy_features.size(0), spec_.action_dim}, device_))
      .mean_action;
}

torch::Tensor Learner::value_estimate(const torch::Tensor& observations, const torch::Tensor& actions) {
  torch::NoGradGuard no_grad;
  Encodings h;
  const torch::Tensor obs = observations.to(device_);
  h.student = encode_student(obs).feature;
  if (config_.pixels()) h.teacher = teacher_encoder->forward(obs);
  const auto [q1, q2] = critic_estimates(h, actions.to(device_));
  return torch::min(q1, q2);
}

namespace {
// joint keeps the name of the one optimiser checkpoints had before
// contrastive_step existed, so that they still load.
const char* critic_optimizer_key(bool separate) { return separate ? "critic_opt" : "representation_opt"; }
}  // namespace

void Learner::save(const std::string& path) const {
  torch::serialize::OutputArchive archive;
  archive.write("signature", c10::IValue(signature(config_, spec_)));
  archive.write("update_count", torch::tensor(static_cast<int64_t>(update_count_)));
  archive.write("generator", generator_.get_state());
  torch::serialize::OutputArchive networks, critic_opt, actor_opt, alpha_opt;
  modules_->save(networks);
  critic_opt_->save(critic_opt);
  actor_opt_->save(actor_opt);
  alpha_opt_->save(alpha_opt);
  archive.write("networks", networks);
  archive.write(critic_optimizer_key(contrastive_opt_ != nullptr), critic_opt);
  if (contrastive_opt_) {
    torch::serialize::OutputArchive contrastive_opt;
    contrastive_opt_->save(contrastive_opt);
    archive.write("contrastive_opt", contrastive_opt);
  }
  if (curl_encoder_opt_) {
    torch::serialize::OutputArchive curl_encoder_opt;
    curl_encoder_opt_->save(curl_encoder_opt);
    archive.write("curl_encoder_opt", curl_encoder_opt);
  }
  archive.write("actor_opt", actor_opt);
  archive.write("alpha_opt", alpha_opt);
  // Torch's own file writer aborts the process when a write fails (its
  // destructor throws): it is handed a writer that reports every chunk
  // written, and a failure is reported here once it is done. Streamed, not
  // staged in memory (a copy of the learner would stay in the heap).
  std::ofstream out(path, std::ios::binary);
  bool failed = !out;
  archive.save_to([&](const void* data, std::size_t size) -> std::size_t {
    if (!failed) failed = !out.write(static_cast<const char*>(data), static_cast<std::streamsize>(size));
    return size;
  });
  out.close();
  if (failed || !out) throw std::runtime_error("writing '" + path + "' failed (disk full or not writable)");
}

void Learner::load(const std::string& path) {
  Learner fresh(config_, spec_, 0);
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(path, fresh.device_);  // optimiser moments beside their parameters
    c10::IValue saved_signature;
    archive.read("signature", saved_signature);
    const std::string expected = signature(config_, spec_);
    const bool fits = config_.pixels()
                          ? saved_signature.toStringRef() == expected
                          : without_pixels(saved_signature.toStringRef()) == without_pixels(expected);
    if (!fits) {
      throw std::runtime_error("it was made for '" + saved_signature.toStringRef() + "', this learner is '" +
                               expected + "'");
    }
    torch::Tensor count, generator_state;
    archive.read("update_count", count);
    archive.read("generator", generator_state);
    torch::serialize::InputArchive networks, critic_opt, actor_opt, alpha_opt;
    archive.read("networks", networks);
    archive.read(critic_optimizer_key(fresh.contrastive_opt_ != nullptr), critic_opt);
    archive.read("actor_opt", actor_opt);
    archive.read("alpha_opt", alpha_opt);
    fresh.modules_->load(networks);
    fresh.critic_opt_->load(critic_opt);
    if (fresh.contrastive_opt_) {
      torch::serialize::InputArchive contrastive_opt;
      archive.read("contrastive_opt", contrastive_opt);
      fresh.contrastive_opt_->load(contrastive_opt);
    }
    if (fresh.curl_encoder_opt_) {
      torch::serialize::InputArchive curl_encoder_opt;
      archive.read("curl_encoder_opt", curl_encoder_opt);
      fresh.curl_encoder_opt_->load(curl_encoder_opt);
    }
    fresh.actor_opt_->load(actor_opt);
    fresh.alpha_opt_->load(alpha_opt);
    fresh.generator_.set_state(generator_state.to(torch::kCPU));
    fresh.update_count_ = count.item<int64_t>();
  } catch (const c10::Error& error) {
    throw std::runtime_error("checkpoint '" + path + "' cannot be loaded: " + error.what_without_backtrace());
  } catch (const std::runtime_error& error) {
    throw std::runtime_error("checkpoint '" + path + "' does not fit: " + error.what());
  }
  auto observer = std::move(on_draw);  // the caller's, not the fresh learner's (none)
  *this = std::move(fresh);
  on_draw = std::move(observer);
}

}  // namespace rltsc_agent
