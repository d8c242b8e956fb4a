#pragma once

#include <map>
#include <string>
#include <vector>

namespace rltsc_agent {

/// Every switch of the learning algorithm (docs/learner.md),
/// with the spec's defaults. YAML keys are the field names, dotted where the
/// spec groups them (tsc.teacher_grad, aug.subpixel).
struct AgentConfig {
  std::string mode = "rltsc";   ///< curl | rltsc_no_tsc | rltsc | sac_state
  int residual_blocks = 2;      ///< residual encoder depth
  int feature_dim = 50;         ///< encoder output
  int hidden_dim = 1024;        ///< actor and critic MLP width
  int projection_dim = 128;     ///< contrastive projection / prediction output
  int projection_hidden = 512;  ///< their hidden width
  int batch_size = 512;
  int replay_capacity = 100000;  ///< transitions
  int frame_stack = 3;
  double gamma = 0.99;
  double critic_lr = 1e-3;  ///< critic heads and encoders
  double actor_lr = 1e-3;
  double contrastive_lr = 1e-3;  ///< projection, prediction, W
  double alpha_lr = 1e-4;
  double alpha_beta1 = 0.5;
  double init_temperature = 0.1;
  double critic_tau = 0.01;        ///< critic target EMA rate
  double encoder_momentum = 0.95;  ///< teacher EMA m: v_t <- m v_t + (1 - m) v_s
  int actor_update_every = 2;
  int target_update_every = 2;
  int updates_per_step = 1;
  int init_random_steps = 1000;  ///< agent steps of uniform random actions
  double log_std_min = -10;
  double log_std_max = 2;
  bool tsc_teacher_grad = true;                 ///< tsc.teacher_grad: TD error trains the teacher
  std::string tsc_target_encoders = "current";  ///< tsc.target_encoders: current | ema_copy
  bool aug_subpixel = true;                     ///< aug.subpixel: continuous shifts (false: DrQ crop)
  int aug_pad = 4;                              ///< aug.pad: pixels, also the shift range
  /// own: the actor has its own Linear+LayerNorm on the student's detached
  /// conv output (CURL); shared: it reads the critic's detached feature.
  std::string actor_head = "own";
  /// separate: the TD loss and InfoNCE each step their own Adam (CURL);
  /// joint: one Adam step on J_Q + InfoNCE.
  std::string contrastive_step = "separate";
  /// one_pass: one forward pass serves the critic and InfoNCE, the actor
  /// reads its features; curl (curl mode only, CURL's update): critic step,
  /// then the actor on a fresh pass, the EMAs, then InfoNCE on a fresh pass
  /// with the key encoder just updated, stepped by two Adams (CURL's
  /// encoder_optimizer and cpc_optimizer).
  std::string update_order = "one_pass";
  /// The policy's tanh correction: exact (2 (log 2 - u - softplus(-2u)))
  /// or curl (CURL's log(relu(1 - tanh(u)^2) + 1e-6)).
  std::string log_prob_squash = "exact";
  int encoder_chunk = 0;  ///< run encoders over batches in chunks (0: whole)
  /// CPU bf16 autocast for the encoders: auto | true | false. auto: on where
  /// the CPU computes bf16 natively (cpu_has_native_bf16), where it makes an
  /// update ~2x faster; elsewhere oneDNN emulates it, slower than fp32.
  std::string bf16 = "auto";
  /// NHWC convolutions, what makes bf16 fast (alone, in fp32, they are
  /// slower): auto | true | false; auto: with bf16.
  std::string channels_last = "auto";
  /// bf16 autocast for the hidden layers of the critic, actor and
  /// contrastive MLPs (their output layers stay fp32): auto | true | false;
  /// auto: with bf16 in the pixel modes (sac_state stays fp32). In fp32
  /// they run on one BLAS thread (blas_threads).
  std::string bf16_mlp = "auto";
  /// The encoders' ReLU and residual sums inside oneDNN's convolutions (one
  /// pass over each activation map instead of two or three): auto | true |
  /// false; auto: with bf16 and channels_last, where the library was built
  /// with oneDNN's headers.
  std::string fused_conv = "auto";
  /// The fused convolutions' weight and bias gradients in the core's own
  /// AVX512-BF16 loop (conv_weight_grad.h), fp32, instead of oneDNN's:
  /// auto | true | false; auto: with fused_conv on a CPU with AVX512-BF16 and
  /// without AMX (where oneDNN has AMX kernels for them; not measured here).
  std::string conv_weight_grad = "auto";
  std::string device = "cpu";  ///< cpu | cuda
  int threads = 2;             ///< intra-op threads on CPU
  int blas_threads = 1;        ///< OpenBLAS's own thread pool (see set_blas_threads)

  bool use_bf16() const;
  bool use_channels_last() const;
  bool use_bf16_mlp() const;
  bool use_fused_conv() const;
  bool use_conv_weight_grad() const;
  bool pixels() const { return mode != "sac_state"; }
  bool tsc() const { return mode == "rltsc"; }
  /// curl mode: CURL's plain encoder and W on features; others: residual + heads.
  bool curl_encoder() const { return mode == "curl"; }
  bool actor_has_own_head() const { return pixels() && actor_head == "own"; }
  bool separate_contrastive_step() const { return pixels() && contrastive_step == "separate"; }
  bool curl_update_order() const { return update_order == "curl"; }

  /// std::invalid_argument unless mode is one of the four.
  void validate_mode() const;
  /// Throws std::invalid_argument naming the first bad field.
  void validate() const;
};

/// Whether this CPU has bf16 arithmetic in hardware (AVX512-BF16 or AMX),
/// from the kernel's CPU flags.
bool cpu_has_native_bf16();

/// Whether the CPU has AMX tiles for bf16 (/proc/cpuinfo's amx_bf16).
bool cpu_has_amx_bf16();

/// "bf16 autocast, channels-last (bf16=auto, CPU has native bf16)" or
/// "fp32 (...)": what bf16 / channels_last resolve to, for logs.
std::string encoder_precision(const AgentConfig& config);

/// What the in-process trainer runs.
struct TrainConfig {
  /// A registered task's name or a task file's path (made absolute by
  /// resolve_config, so that a resume from elsewhere finds it).
  std::string task = "cartpole_swingup";
  /// A task file's rltsc_sim::task_file_digest when the run began ("" for a
  /// registered task): checkpoint_run refuses the file once it has changed.
  std::string task_digest;
  /// The robot's command units, as "k1 k2 ..." per action dimension ("" =
  /// the action itself): from the task file's `command`, recorded so that a
  /// deployed policy publishes what the run trained for.
  std::string command_scale, command_offset;
  int action_repeat = 0;    ///< 0: the task's own (resolve_config fills it in)
  long env_steps = 100000;  ///< environment steps (agent steps x repeat)
  long eval_every = 10000;  ///< environment steps between evaluations
  int eval_episodes = 10;
  long checkpoint_every = 50000;  ///< environment steps; 0: only at the end
  int seed = 1;
  std::string output_dir = "runs/default";
  int log_every = 1000;  ///< environment steps between progress lines
  /// A checkpoint folder to continue from ("" = start fresh). The run goes
  /// on in output_dir exactly as if it had never stopped.
  std::string resume;
  /// Domain randomisation of the training environments: rltsc_sim keys
  /// ("visual.level" -> "color_hard"), from the config's randomize.* keys,
  /// over the task's own defaults. Empty: none (or the task file's).
  std::map<std::string, std::string> randomize;
  /// The evaluation's changes to that (eval_randomize.* keys). Evaluation
  /// always draws held-out worlds, disjoint from the training ones.
  std::map<std::string, std::string> eval_randomize;
  /// Visual levels also evaluated at each evaluation, in-process, each on
  /// held-out worlds (eval_levels.csv, one row per level): "none color_hard".
  std::string eval_levels;

  std::vector<std::string> eval_level_list() const;
  void validate() const;
};

/// "0.5 1 2" <-> {0.5, 1, 2} (exact: 17 significant digits); std::invalid_argument
/// naming `what` for a token that is not a finite number.
std::vector<double> numbers_from_text(const std::string& text, const std::string& what);
std::string numbers_to_text(const std::vector<double>& values);

/// The name the task's environments report (EnvironmentSpec::task): a
/// registered task's own, or the `name` in a task file.
std::string task_name(const std::string& task);

/// Both configs, as resolved from files and overrides.
struct ResolvedConfig {
  AgentConfig agent;
  TrainConfig train;
};

/// Applies "key: value" settings. Unknown keys and unparsable values throw
/// std::invalid_argument naming the key (a typo must not be ignored).
void apply_setting(ResolvedConfig& config, const std::string& key, const std::string& value);

/// Loads a YAML file of settings (nested maps flatten to dotted keys).
/// Throws std::runtime_error naming the file if it is missing or malformed.
void apply_yaml_file(ResolvedConfig& config, const std::string& path);

/// Every settable key ("mode", "tsc.teacher_grad", ...), in table order.
std::vector<std::string> config_keys();

/// The project's config folder (defaults.yaml, modes/, tasks/, protocols/):
/// share/rltsc_agent/config of this devel or install space, or
/// $RLTSC_CONFIG_DIR (rltsc_sim::find_share_dir); std::runtime_error if none.
std::string default_config_dir();

/// defaults.yaml + modes/<mode>.yaml + tasks/<task>.yaml (mode and task
/// from overrides if given) + "key=value" overrides, then validation; an
/// action repeat of 0 becomes the task's own. An unknown task throws
/// std::invalid_argument naming the known ones.
/// With resume=CHECKPOINT among the overrides, the run goes on with the
/// settings it was trained with: its config.yaml (checkpoint_run) replaces
/// the files, and only the overrides given change it (a default changed
/// since does not reach a run half done).
ResolvedConfig resolve_config(const std::string& config_dir, const std::vector<std::string>& overrides);

/// The config a checkpoint was trained with and its learner file: for
/// `checkpoint` a checkpoint folder or a learner.pt, the run's config.yaml
/// beside or above it, then "key=value" `settings` (device, threads, ...).
/// Keys a config.yaml lacks were added after it was written: they take the
/// value that reproduces the behaviour of that time (legacy_defaults()).
/// std::runtime_error naming the path if something is missing.
struct CheckpointRun {
  ResolvedConfig config;
  std::string learner_path;
};
CheckpointRun checkpoint_run(const std::string& checkpoint, const std::vector<std::string>& settings = {});

/// The values of keys added later that reproduce what runs without them did
/// (actor_head=shared, contrastive_step=joint, bf16_mlp=false).
std::vector<std::pair<std::string, std::string>> legacy_defaults();

/// Every key and its value, one "key: value" per line (logged and saved
/// with every checkpoint).
std::string to_yaml(const ResolvedConfig& config);

}  // namespace rltsc_agent
