# curl mode = CURL's code (docs/learner.md). CURL crops 84x84
# at random out of a 100x100 render (centre crop to act); our replay holds
# 84x84 frames, so the stated stand-in is an integer shift of up to 8 pixels
# with replicate padding (unshifted to act and evaluate).
aug:
  subpixel: false
  pad: 8
