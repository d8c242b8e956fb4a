# Where a training session stands; published by rltsc_agent_node.
Header header
string mode                 # curl | rltsc_no_tsc | rltsc | sac_state
string task
int64 env_steps             # environment (control) steps so far
int64 env_steps_total       # the run's target
int64 agent_steps           # actions taken (env_steps / action_repeat): transitions stored
int64 lost_steps            # actions whose Step call failed (a simulator went away): not stored
int64 updates               # learner updates so far
int32 episodes              # training episodes finished
float64 updates_per_second  # of the updates themselves
float64 last_episode_return
float64 last_eval_mean      # latest evaluation (10 deterministic episodes by default)
float64 last_eval_std
int64 last_eval_env_steps   # when it was taken
float64 critic_loss
float64 contrastive_loss
float64 actor_loss
float64 alpha
float64 elapsed_s
float64 eta_s            # time left at this session's learning pace; -1: not known yet (random steps)
