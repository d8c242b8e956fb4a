# The RLTSC paper's ablation (Table III): CURL, then the new contrastive
# parts without TSC, then TSC; six tasks, 3 seeds, read at 500k steps.
name: dmc_ablation
report: table3
tasks: [finger_spin, cartpole_swingup, reacher_easy, cheetah_run, walker_walk, ball_in_cup_catch]
modes: [curl, rltsc_no_tsc, rltsc]
seeds: 3
budget:
  env_steps: 500000
  eval_every: 10000
  report_at: [500000]
settings:
  device: cuda                # the GPU Slurm gives each run (gpus below); docs/gpu.md
  eval_episodes: 10
  checkpoint_every: 10000
slurm:
  time: "2-00:00:00"
  cpus_per_task: 8
  gpus: 1
  signal_lead_s: 600
