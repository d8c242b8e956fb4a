# sac_state = CURL's SAC with its identity encoder (docs/learner.md): its tanh
# correction of the log-probability. Runs published before this file ran the
# exact correction (their config.yaml says log_prob_squash: exact).
log_prob_squash: curl
