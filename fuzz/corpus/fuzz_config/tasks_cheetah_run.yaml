# cheetah_run: CURL's lower learning rate (its action repeat, 4, is in its
# definition, rltsc_sim/core/src/tasks/cheetah_run.cpp).
task: cheetah_run
critic_lr: 0.0002
actor_lr: 0.0002
contrastive_lr: 0.0002
