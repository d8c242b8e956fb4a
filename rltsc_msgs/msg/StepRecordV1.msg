# StepRecord as it was before run ids (bags written until 2026-12-18): the same
# fields, so the same MD5 sum; rltsc_tools' bag reader takes either.
uint8 FIRST=0
uint8 MID=1
uint8 LAST=2
Header header               # stamp: simulated time of the resulting observation
int64 episode_id
int64 step_index            # agent steps taken in this episode, this one included
float64[] action            # as received (the actuators clamp to [-1, 1])
float64[] state             # the physical-state observation reached
float64 reward
float64 discount
uint8 step_type             # MID, or LAST at the end of the episode
