# The RLTSC paper's DMControl protocol (Table I): six tasks, 10 seeds, each
# run trained to 500k environment steps and read at 100k and 500k.
#   rltsc_sweep submit config/protocols/dmc_table1.yaml --slurm --partition gpu
#   rltsc_sweep report runs/sweeps/dmc_table1
name: dmc_table1
report: table1
tasks: [finger_spin, cartpole_swingup, reacher_easy, cheetah_run, walker_walk, ball_in_cup_catch]
modes: [rltsc, curl, sac_state]
seeds: 10                     # 1..10
budget:
  env_steps: 500000
  eval_every: 10000
  report_at: [100000, 500000]
settings:                     # rltsc_train keys (config/defaults.yaml), every run
  device: cuda                # the GPU Slurm gives each run (gpus below); docs/gpu.md
  eval_episodes: 10
  checkpoint_every: 10000
slurm:
  time: "2-00:00:00"
  cpus_per_task: 8
  gpus: 1
  signal_lead_s: 600          # SIGUSR1 this long before the limit: checkpoint, requeue
