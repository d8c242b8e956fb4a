# Common defaults of the learner and trainer (shared/spec/rltsc-algorithm.md).
# Per-task files in tasks/ override these; command-line key=value overrides both.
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
residual_blocks: 2
tsc:
  teacher_grad: true
  target_encoders: current   # current | ema_copy
aug:
  subpixel: true
  pad: 4
device: cpu
threads: 2
# OpenBLAS (libtorch's fp32 matrix products on Debian) runs its own pthreads;
# they compete for the cores with the OpenMP threads oneDNN and ATen leave
# spinning, and on 2 cores 1 is measured fastest (1.7 -> 2.4 rltsc updates/s).
blas_threads: 1

env_steps: 100000
eval_every: 10000
eval_episodes: 10
checkpoint_every: 50000
