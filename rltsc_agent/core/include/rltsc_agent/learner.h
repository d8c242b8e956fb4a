#pragma once

#include <torch/torch.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "rltsc_agent/config.h"
#include "rltsc_agent/networks.h"
#include "rltsc_agent/replay_buffer.h"
#include "rltsc_sim/environment.h"

namespace rltsc_agent {

/// Sets libtorch's thread count and keeps freed heap memory for reuse: an
/// update allocates and frees tens of 30-40 MB tensors, and glibc's default
/// (mmap and unmap each one) spends much of the update in page faults.
/// Process-wide; called once by the programs that train.
void prepare_training_process(const AgentConfig& config);

/// Sets the size of OpenBLAS's thread pool when libtorch's BLAS is OpenBLAS
/// (found at run time; returns false, changing nothing, for any other BLAS).
/// OpenBLAS's pthreads and the OpenMP threads of oneDNN and ATen do not
/// know about each other: with both at 2 on 2 cores they take turns spinning.
bool set_blas_threads(int threads);

/// Observation and action sizes the learner builds its networks from.
struct ObservationSpec {
  int64_t action_dim = 0;
  int64_t state_dim = 0;  ///< sac_state input
  int64_t channels = 0;   ///< 3 * frame_stack for pixels
  int64_t height = 0, width = 0;
};

/// The observation spec a learner is built with, from an environment's
/// spec: the agent stacks `frame_stack` frames of image_channels itself.
ObservationSpec observation_spec(const rltsc_sim::EnvironmentSpec& spec, int frame_stack);

/// What one update measured, for the caller to log.
struct UpdateMetrics {
  double critic_loss = 0;
  double contrastive_loss = 0;
  double actor_loss = 0;
  double alpha_loss = 0;
  double alpha = 0;
  double q_mean = 0;
  bool actor_updated = false;
};

/// The augmented views of one batch, on the learner's device; pixel views
/// in the encoders' input format (EncoderImpl::input_format: scaled, cast,
/// laid out), for encode_input / forward_input.
struct AugmentedBatch {
  torch::Tensor obs_student, obs_teacher;            ///< o_s, o_t (pixels) or the state
  torch::Tensor next_obs_student, next_obs_teacher;  ///< o'_s, o'_t
  torch::Tensor action, reward, discount;
};

/// Twin Q values [B, 1] each.
using TwinQ = std::pair<torch::Tensor, torch::Tensor>;

/// Teacher-Student Collaboration (paper eq. 5-6): each twin's value is the
/// mean of its estimate on the student's feature and on the teacher's.
/// Used for the current critic's q_j and for the target critic's V'_j.
TwinQ teacher_student_average(const TwinQ& on_student, const TwinQ& on_teacher);

/// TSC-SAC (and its ablation modes) as docs/learner.md describes them.
///
/// Optimisers:
/// - contrastive_step=separate (CURL): `critic` (critic heads, student
///   encoder, the teacher encoder when TSC trains it by SGD) on J_Q, and
///   `contrastive` (student encoder, projection, prediction, W) on InfoNCE,
///   both gradients taken at the same weights from one forward pass;
/// - contrastive_step=joint: one `critic` optimiser over both groups,
///   stepped once on J_Q + InfoNCE;
/// - actor: the policy MLP and, under actor_head=own, the actor's own
///   Linear+LayerNorm head (its loss never reaches a convolution);
/// - temperature: log alpha.
/// The teacher encoder and teacher projection otherwise follow the student
/// by EMA; the target critic follows the critic heads by EMA.
class Learner {
 public:
  Learner(const AgentConfig& config, const ObservationSpec& spec, std::uint64_t seed);

  /// One gradient update: augment, encode, critic (+TSC) and contrastive,
  /// then actor and temperature, then the EMAs, each on its own schedule.
  UpdateMetrics update(const Batch& batch);

  /// Action for one observation: pixels uint8 [C, H, W] (unshifted) or a
  /// float state [S]. Deterministic = tanh of the mean.
  std::vector<float> act(const torch::Tensor& observation, bool deterministic);

  // Offline evaluation (batched, unaugmented, no gradient).
  /// The critic's input (student features; states pass through) and the
  /// actor's input for observations [B, ...], from one student encoding.
  struct ObservationFeatures {
    torch::Tensor critic, policy;
  };
  ObservationFeatures encode_observations(const torch::Tensor& observations);
  /// The actor's input for observations [B, ...] (its own head under
  /// actor_head=own, else the student feature).
  torch::Tensor policy_features(const torch::Tensor& observations);
  /// The deterministic action tanh(mu) for policy features [B, F].
  torch::Tensor deterministic_actions(const torch::Tensor& policy_features);
  /// The critic's estimate min_j q_j for observations and actions, with the
  /// TSC average of student and teacher in the TSC modes.
  torch::Tensor value_estimate(const torch::Tensor& observations, const torch::Tensor& actions);

  /// The pieces of update(), public so that tests can check each equation.
  AugmentedBatch augment(const Batch& batch);
  struct Encodings {
    torch::Tensor student, teacher;  ///< f_s(o_s), f_t(o_t) (teacher undefined if unused)
    torch::Tensor student_conv;      ///< the student's conv output on o_s (actor_head=own)
  };
  Encodings encode(const AugmentedBatch& views);
  /// TD target y (no gradient).
  torch::Tensor td_target(const AugmentedBatch& views);
  /// q_1, q_2 of the current critic (TSC: mean over student and teacher).
  TwinQ critic_estimates(const Encodings& h, const torch::Tensor& action);
  /// J_Q = sum_j mean((q_j - y)^2).
  torch::Tensor critic_loss(const Encodings& h, const AugmentedBatch& views, UpdateMetrics& m);
  /// InfoNCE over the batch; `logits_out`, if given, receives the logits (row max subtracted).
  torch::Tensor contrastive_loss(const Encodings& h, UpdateMetrics& m, torch::Tensor* logits_out = nullptr);
  /// Steps the critic and contrastive optimisers on J_Q and InfoNCE (either
  /// may be undefined: no gradient), separately or jointly per the config.
  void step_representation(const torch::Tensor& critic_loss, const torch::Tensor& contrastive_loss);
  /// The actor's input for the encodings of an update (detached from every
  /// encoder).
  torch::Tensor policy_input(const Encodings& h);
  /// J_pi (the critic heads on the detached critic feature) and J_alpha,
  /// with the policy's log-probabilities, no step.
  struct PolicyLosses {
    torch::Tensor actor, alpha, log_prob;
    torch::Tensor q1, q2;  // the critics at the policy's action (J_pi's min is of these)
  };
  PolicyLosses actor_and_alpha_losses(const Encodings& h);
  void update_actor_and_alpha(const Encodings& h, UpdateMetrics& m);
  void update_targets();

  torch::Tensor alpha() const { return log_alpha_.exp(); }
  /// The learner's RNG (augmentation shifts, policy noise); tests replay it.
  at::Generator& generator() { return generator_; }
  std::int64_t update_count() const { return update_count_; }
  const AgentConfig& config() const { return config_; }
  const ObservationSpec& spec() const { return spec_; }
  const torch::optim::Adam& critic_optimizer() const { return *critic_opt_; }
  /// Null under contrastive_step=joint and for sac_state.
  const torch::optim::Adam* contrastive_optimizer() const { return contrastive_opt_.get(); }
  /// The actor's (with its own head, if any).
  const torch::optim::Adam& actor_optimizer() const { return *actor_opt_; }
  /// Every optimiser by name: critic, contrastive (if any), curl_encoder
  /// (update_order=curl), actor, alpha.
  std::vector<std::pair<std::string, const torch::optim::Adam*>> optimizers() const;
  /// Every parameter by its checkpoint name (student_encoder.fc.weight, ...).
  std::map<std::string, torch::Tensor> named_parameters() const;

  /// Called with each random draw an update makes, by name, when set: the
  /// views (obs_student, obs_teacher, next_obs_student, next_obs_teacher)
  /// and the policy noise (td_target_noise, actor_noise; act_noise when
  /// acting), so that a peer learner can be fed the same ones.
  std::function<void(const std::string& what, const torch::Tensor& draw)> on_draw;

  /// Writes/reads networks, optimisers, counters and RNG state. load()
  /// reads everything into fresh objects first and throws
  /// std::runtime_error naming the file on any mismatch, leaving this
  /// learner as it was.
  void save(const std::string& path) const;
  void load(const std::string& path);

  // Networks, exposed read-only for tests and tools.
  Encoder student_encoder{nullptr}, teacher_encoder{nullptr};
  Encoder student_target_encoder{nullptr}, teacher_target_encoder{nullptr};  ///< ema_copy only
  Critic critic{nullptr}, target_critic{nullptr};
  Actor actor{nullptr};
  FeatureHead actor_head{nullptr};  ///< actor_head=own only
  torch::nn::Sequential projection{nullptr}, teacher_projection{nullptr}, prediction{nullptr};
  torch::Tensor bilinear_w;

 private:
  /// Student conv output and feature of observations (states: feature only).
  EncoderOutput encode_student(const torch::Tensor& obs);
  /// The same for an augmented view, already in the encoder's input format.
  EncoderOutput encode_student_view(const torch::Tensor& view);
  torch::Tensor policy_input(const EncoderOutput& student);
  torch::Tensor normal_noise(int64_t rows, const char* what);
  void build_optimizers();
  /// update_order=curl: CURL's update() (critic, actor on a fresh pass, EMAs,
  /// InfoNCE on a fresh pass stepped by two Adams).
  UpdateMetrics update_in_curls_order(const Batch& batch);
  /// The student's feature and conv output of a view (no teacher).
  Encodings student_encodings(const torch::Tensor& view);
  void step_contrastive_as_curl(const torch::Tensor& contrastive_loss);

  AgentConfig config_;
  ObservationSpec spec_;
  torch::Device device_;
  std::shared_ptr<torch::nn::Module> modules_;  // owns every network, for save/load
  torch::Tensor log_alpha_;
  double target_entropy_;
  std::unique_ptr<torch::optim::Adam> critic_opt_, contrastive_opt_, actor_opt_, alpha_opt_;
  std::unique_ptr<torch::optim::Adam> curl_encoder_opt_;  // update_order=curl only
  std::vector<torch::Tensor> contrastive_parameters_;     // what contrastive_opt_ steps
  at::Generator generator_;
  std::int64_t update_count_ = 0;
};

}  // namespace rltsc_agent
