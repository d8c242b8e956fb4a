# Published by rltsc_sim_node when an episode ends: its score, and (in
# free_run mode) how many steps ran on a command that had not been renewed
# and how many on the safe action because commands had stopped.
Header header               # stamp: simulated time of the episode's last observation
string task
int64 episode_id
int64 seed                  # the episode's reset seed; -1: the reset RNG's stream continued
int64 steps                 # agent steps taken
float64 episode_return      # sum of the step rewards (the StepRecord rewards)
int64 commands_received     # free_run: commands that arrived during the episode
int64 held_steps            # free_run: steps that re-applied the previous command (zero-order hold)
int64 forced_steps          # free_run: steps that applied the safe action: no command yet, or none for ~command_timeout
