# arm_reach: this project's own three-joint arm (rltsc_sim/mjcf/arm.xml)
# must bring its hand onto a target placed at random on the floor in front
# of it, seen by a fixed camera over the workspace. docs/tasks.md explains
# every line.
name: arm_reach
description: three-joint position-controlled arm, hand to a random target on the floor
model: package://rltsc_sim/mjcf/arm.xml
control_timestep: 0.02     # s: 4 physics steps of 0.005 s
action_repeat: 4           # agent steps of 0.08 s
episode_length: 250        # control steps: 5 s
camera: {name: workspace, width: 84, height: 84}

# The agent acts in [-1, 1]; each action sets its servo's target over the
# actuator's ctrlrange in radians (the MJCF's; a range: here narrows it).
actuators: [base_yaw, shoulder, elbow]
# What a deployed policy publishes: the servo targets themselves, in
# radians, as the arm's joint-position driver takes them.
command: ctrl

observation:               # for sac_state; the pixel agent sees the camera
  - joint_positions: [base_yaw, shoulder, elbow]
  - joint_velocities: [base_yaw, shoulder, elbow]
  - offset: {from: site/tip, to: body/target}   # hand to target, world frame

# 1 within 4 cm of the target, falling off smoothly to 0.1 at 30 cm, so
# that every step says whether the hand came closer.
reward:
  tolerance:
    of: {distance: {from: site/tip, to: body/target}}
    bounds: [0, 0.04]
    margin: 0.3
    sigmoid: gaussian
    value_at_margin: 0.1

# What "solved" means here: the hand within 4 cm for 200 of the 250 steps.
success: {return_at_least: 200}

reset:                     # drawn in this order from the episode's stream
  - joint_position: [base_yaw, shoulder, elbow]
    uniform: range
  - place: target          # on the floor, anywhere in a ring around the base
    polar: {angle: [-pi, pi], radius: [0.15, 0.32]}
