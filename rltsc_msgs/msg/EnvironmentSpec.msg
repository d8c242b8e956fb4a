# What a simulator offers a learner: sizes of actions and observations.
string task                 # registered task name, e.g. cartpole_swingup
int32 action_dim            # actions are in [action_low, action_high], actuator order
string[] actuator_names     # one per action dimension (the MJCF actuator names)
float64[] action_low        # per dimension; the actuators clamp to these
float64[] action_high
int32 state_dim             # length of the physical-state vector
int32 image_width           # pixels; 0 if the simulator does not render
int32 image_height          # pixels
int32 image_channels        # per frame (3: rgb8)
int32 frame_stack           # frames a learner is expected to stack
int32 action_repeat         # control steps per agent step
float64 control_timestep    # seconds per control step
int32 episode_agent_steps   # agent steps per episode: ceil(1000 / action_repeat)
string camera_frame_id      # optical frame of the observation camera
