# walker_walk: the pixel-RL literature's action repeat.
task: walker_walk
action_repeat: 2
