# DMControl-100k alone (Table I's first block): six tasks, 10 seeds, 100k
# environment steps. A fifth of dmc_table1's cost; what fits a CPU machine.
name: dmc100k
report: table1
tasks: [finger_spin, cartpole_swingup, reacher_easy, cheetah_run, walker_walk, ball_in_cup_catch]
modes: [rltsc, curl, sac_state]
seeds: 10
budget:
  env_steps: 100000
  eval_every: 10000
  report_at: [100000]
settings:
  eval_episodes: 10
  checkpoint_every: 10000
slurm:
  time: "1-00:00:00"
  cpus_per_task: 8             # CPU nodes; for GPU nodes add gpus: 1 and settings device: cuda
  signal_lead_s: 600
