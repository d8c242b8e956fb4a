# ball_in_cup_catch: learner defaults of this task (its action repeat is in its definition,
# rltsc_sim/core/src/tasks/; the action_repeat key overrides it).
task: ball_in_cup_catch
