# curl mode = CURL's code (docs/learner.md). CURL crops 84x84
# at random out of a 100x100 render (centre crop to act); our replay holds
# 84x84 frames, so the stated stand-in is an integer shift of up to 8 pixels
# with replicate padding (unshifted to act and evaluate).
aug:
  subpixel: false
  pad: 8
# CURL's update step for step (docs/learner.md): its order of steps and its
# two Adams on InfoNCE, and its tanh correction of the log-probability.
update_order: curl
log_prob_squash: curl
