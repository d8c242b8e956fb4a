# cartpole_swingup: learner defaults of this task (its action repeat is in its definition,
# rltsc_sim/core/src/tasks/; the action_repeat key overrides it).
task: cartpole_swingup
