# reacher_easy as a task file: the same observations, rewards and resets as
# the registered C++ class (rltsc_sim/core/src/tasks/reacher_easy.cpp).
# A two-link planar arm must put its fingertip on a target placed at random.
name: reacher_easy
description: two-link arm, fingertip to a large random target (DMC reacher easy)
model: package://rltsc_sim/mjcf/reacher.xml   # or a path relative to this file
control_timestep: 0.02     # s; the model's timestep is 0.02 s, so 1 substep
action_repeat: 4           # the pixel-RL literature's
episode_length: 1000       # control steps (20 s)
camera: {name: fixed, width: 84, height: 84}

observation:               # 6 values, in this order
  - joint_positions: [shoulder, wrist]
  - offset: {from: body/finger, to: body/target, axes: xy}
  - joint_velocities: [shoulder, wrist]

# 1 while the fingertip touches the target: radii 0.05 + 0.01 m
reward:
  tolerance:
    of: {distance: {from: body/finger, to: body/target, axes: xy}}
    bounds: [0, 0.06]

reset:                     # drawn in this order from the episode's stream
  - joint_position: shoulder
    uniform: [-pi, pi]
  - joint_position: wrist
    uniform: range         # the joint's own range, +-160 degrees
  - place: target          # a mocap body; x = r sin(angle), y = r cos(angle)
    polar: {angle: [0, 2pi], radius: [0.05, 0.20], axes: [y, x]}
