# cartpole_swingup: the pixel-RL literature's action repeat.
task: cartpole_swingup
action_repeat: 8
