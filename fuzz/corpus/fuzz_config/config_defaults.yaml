# Every key of the learner and trainer, with its default (docs/learner.md).
# Per-mode files in modes/, then per-task files in tasks/ override these;
# command-line key=value overrides all.
mode: rltsc            # curl | rltsc_no_tsc | rltsc | sac_state
batch_size: 512
replay_capacity: 100000
frame_stack: 3
gamma: 0.99
critic_lr: 0.001
actor_lr: 0.001
contrastive_lr: 0.001
alpha_lr: 0.0001
alpha_beta1: 0.5
init_temperature: 0.1
critic_tau: 0.01
encoder_momentum: 0.95
actor_update_every: 2
target_update_every: 2
init_random_steps: 1000
feature_dim: 50
hidden_dim: 1024
projection_dim: 128     # contrastive projection / prediction output
projection_hidden: 512
log_std_min: -10
log_std_max: 2
updates_per_step: 1
residual_blocks: 2
tsc:
  teacher_grad: true
  target_encoders: current   # current | ema_copy
aug:                  # modes/curl.yaml overrides these for curl mode
  subpixel: true
  pad: 4
actor_head: own               # own (CURL: Linear+LayerNorm of its own on the detached conv output) | shared
contrastive_step: separate    # separate (CURL: an Adam for the TD loss, one for InfoNCE) | joint
device: cpu
threads: 2
# OpenBLAS (libtorch's fp32 matrix products on Debian) runs its own pthreads;
# they compete for the cores with the OpenMP threads oneDNN and ATen leave
# spinning; on 2 cores 1 is measured fastest (rltsc b128: ~1.6 -> ~2.0 updates/s).
blas_threads: 1
# bf16 autocast for the encoders' convolutions on the CPU, with NHWC layout
# (auto | true | false). auto: on where the CPU has bf16 in hardware
# (AVX512-BF16, AMX): ~2x faster updates, losses within a few % of fp32;
# off elsewhere (emulated bf16 is slower than fp32) and on CUDA.
bf16: auto
channels_last: auto     # auto: with bf16
encoder_chunk: 0        # >0: encode batches in chunks of this size (memory)

task: cartpole_swingup
action_repeat: 0        # 0: the task's own (its definition); the resolved value is recorded
seed: 1
env_steps: 100000
eval_every: 10000
eval_episodes: 10
checkpoint_every: 50000
log_every: 1000
output_dir: runs/default
resume: ""              # a checkpoint folder to continue from
