# EpisodeStart as it was before run ids (bags written until 2026-12-18): the same
# fields, so the same MD5 sum; rltsc_tools' bag reader takes either.
Header header               # stamp: simulated time of the first observation
string task
int32 action_repeat
int64 seed                  # the reset's seed; -1: the reset RNG's stream continued
int64 episode_id
int32 image_width           # 0 if the simulator does not render
int32 image_height
string camera               # camera name or index of the observations
float64[] state             # the first physical-state observation
uint8[] initial_state       # the environment state right after the reset: rltsc_sim's versioned
                            # state blob (magic "RLTSCENV", format version; rltsc_sim/environment.h)
