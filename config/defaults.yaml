# Every key of the learner and trainer, with its default (docs/learner.md).
# Per-mode files in modes/, then per-task files in tasks/ override these;
# command-line key=value overrides all. ./rltsc.sh test checks that every key
# rltsc_train accepts is here and in docs/learner.md.

# --- the algorithm
mode: rltsc            # curl | rltsc_no_tsc | rltsc | sac_state (the paper's ablation + state baseline)
batch_size: 512        # transitions per update (the paper's; the evidence runs use 128)
replay_capacity: 100000  # transitions kept (a pixel run's frames: ~21 kB each)
frame_stack: 3         # frames stacked into one observation (9 channels)
gamma: 0.99            # discount
critic_lr: 0.001       # Adam, critic heads and encoders
actor_lr: 0.001        # Adam, actor (and its own head)
contrastive_lr: 0.001  # Adam, projection, prediction and W (contrastive_step=separate)
alpha_lr: 0.0001       # Adam, log temperature
alpha_beta1: 0.5       # its Adam's beta1
init_temperature: 0.1  # alpha at the start
critic_tau: 0.01       # target critic EMA rate: theta' <- (1 - tau) theta' + tau theta
encoder_momentum: 0.95 # teacher EMA m: v_t <- m v_t + (1 - m) v_s
actor_update_every: 2  # critic updates per actor and temperature update
target_update_every: 2 # critic updates per target-critic and teacher EMA
init_random_steps: 1000  # agent steps of uniform random actions before learning
feature_dim: 50        # encoder output
hidden_dim: 1024       # actor and critic MLP width
projection_dim: 128    # contrastive projection / prediction output
projection_hidden: 512 # their hidden width
log_std_min: -10       # the actor's log std is squashed into [min, max]
log_std_max: 2         # its upper bound
updates_per_step: 1    # updates per agent step (per stream with several simulators)
residual_blocks: 2     # residual encoder depth (rltsc modes)
tsc:
  teacher_grad: true         # the TD error trains the teacher too (TSC)
  target_encoders: current   # current | ema_copy: encoders the TD target reads o' through
aug:                  # modes/curl.yaml overrides these for curl mode
  subpixel: true      # continuous shifts, bilinear resampling (false: integer shifts, DrQ's crop)
  pad: 4              # pixels of replicate padding, also the shift range
actor_head: own               # own (CURL: Linear+LayerNorm of its own on the detached conv output) | shared
contrastive_step: separate    # separate (CURL: an Adam for the TD loss, one for InfoNCE) | joint
# one_pass: one forward pass serves the critic and InfoNCE | curl (curl mode:
# CURL's order, fresh passes for the actor and InfoNCE, InfoNCE stepped by two Adams)
update_order: one_pass
log_prob_squash: exact        # the policy's tanh correction: exact | curl (CURL's log(relu(1 - tanh^2) + 1e-6))

# --- where and how fast it runs (no effect on what is computed, beyond rounding)
device: cpu           # cpu | cuda | cuda:N (docs/gpu.md)
threads: 2            # intra-op threads on the CPU
# OpenBLAS (libtorch's fp32 matrix products on Debian) runs its own pthreads;
# they compete for the cores with the OpenMP threads oneDNN and ATen leave
# spinning; on 2 cores 1 is measured fastest (rltsc b128: ~1.6 -> ~2.0 updates/s).
blas_threads: 1
# bf16 autocast for the encoders' convolutions on the CPU, with NHWC layout
# (auto | true | false). auto: on where the CPU has bf16 in hardware
# (AVX512-BF16, AMX): ~2x faster updates, losses within a few % of fp32;
# off elsewhere (emulated bf16 is slower than fp32) and on CUDA.
bf16: auto
channels_last: auto     # NHWC convolutions (auto | true | false); auto: with bf16
# bf16 autocast for the hidden layers of the critic, actor and contrastive
# MLPs (auto | true | false; auto: with bf16 in the pixel modes, sac_state
# stays fp32); their output layers (Q, the
# policy's mean and log-std) stay fp32. In fp32 the MLPs run on one BLAS
# thread, about a sixth of an rltsc update at batch 128 on 2 cores.
bf16_mlp: auto
# The encoders' ReLU and residual sums inside oneDNN's convolutions, one pass
# over each activation map (auto | true | false); auto: with bf16 and
# channels_last, where the library was built with oneDNN's headers.
fused_conv: auto
# Those convolutions' weight and bias gradients in the core's own AVX512-BF16
# loop, summed in fp32 (auto | true | false); auto: with fused_conv on a CPU
# with AVX512-BF16 and without AMX; true is refused where either is missing.
conv_weight_grad: auto
encoder_chunk: 0        # >0: encode batches in chunks of this size (memory)

# --- the training run
task: cartpole_swingup  # cartpole_swingup | finger_spin | reacher_easy | cheetah_run | walker_walk | ball_in_cup_catch, or a task file (.yaml; docs/tasks.md)
task_digest: ""         # set by rltsc_train for a task file: its digest, so that a checkpoint refuses the file once changed
command_scale: ""       # robot command units per action dimension, "k1 k2 ..." ("": the task file's command, else the action)
command_offset: ""      # a deployed policy publishes offset + scale * action (rltsc_policy_node)
action_repeat: 0        # 0: the task's own (its definition); the resolved value is recorded
seed: 1                 # seeds the networks, replay sampling, augmentation and environment resets
env_steps: 100000       # environment steps to train for (agent steps x action repeat)
eval_every: 10000       # environment steps between evaluations (and one at 0)
eval_episodes: 10       # episodes per evaluation (deterministic action, unshifted frames)
checkpoint_every: 50000 # environment steps between checkpoints (and one at the end or a stop)
log_every: 1000         # environment steps between train.csv rows and progress lines
output_dir: runs/default  # config.yaml, train.csv, eval.csv, learner.pt, checkpoint/
resume: ""              # a checkpoint folder to continue from

# --- domain randomisation (docs/randomization.md); off unless set here, on the
# command line or in a task file's randomize block. Training:
#   randomize.visual.level: none | color_easy | color_hard | camera | lights | textures | all
#   randomize.visual.strength: 0..1, randomize.seed: which worlds,
#   randomize.physics.mass / friction / damping / gain: a scale range "LOW HIGH",
#   randomize.physics.gravity_jitter (degrees), randomize.physics.latency ("K" or "KMIN KMAX"
#   control timesteps), randomize.physics.observation_noise (standard deviation).
# eval_randomize.<same keys>: the evaluation's changes to those; evaluation
# always draws held-out worlds, disjoint from the training ones.
eval_levels: ""         # visual levels also evaluated at each evaluation, "none color_hard" or "none,color_hard" (eval_levels.csv)
