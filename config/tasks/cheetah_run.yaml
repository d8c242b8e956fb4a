# cheetah_run: action repeat 4 and CURL's lower learning rate.
task: cheetah_run
action_repeat: 4
critic_lr: 0.0002
actor_lr: 0.0002
contrastive_lr: 0.0002
