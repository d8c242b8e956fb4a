# finger_spin: the pixel-RL literature's action repeat.
task: finger_spin
action_repeat: 2
