# reacher_easy: the pixel-RL literature's action repeat.
task: reacher_easy
action_repeat: 4
