# Published by rltsc_sim_node at every reset: what it takes to re-simulate
# the episode (with the StepRecord actions that follow).
Header header               # stamp: simulated time of the first observation
string task
int32 action_repeat
int64 seed                  # the reset's seed; -1: the reset RNG's stream continued
int64 episode_id
string run_id               # the simulator incarnation that ran it: episode ids are unique within one
int32 image_width           # 0 if the simulator does not render
int32 image_height
string camera               # camera name or index of the observations
float64[] state             # the first physical-state observation
uint8[] initial_state       # the environment state right after the reset: rltsc_sim's versioned
                            # state blob (magic "RLTSCENV", format version; rltsc_sim/environment.h)
