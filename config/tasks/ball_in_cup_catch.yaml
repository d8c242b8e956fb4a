# ball_in_cup_catch: the pixel-RL literature's action repeat.
task: ball_in_cup_catch
action_repeat: 4
