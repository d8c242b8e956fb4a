# walker_walk as a task file: the same observations, rewards and resets as
# the registered C++ class (rltsc_sim/core/src/tasks/walker_walk.cpp).
# A planar biped must stand tall and upright and walk forward at 1 m/s.
name: walker_walk
description: planar biped, stand and walk forward at 1 m/s (DMC walker walk)
model: package://rltsc_sim/mjcf/walker.xml
control_timestep: 0.025
action_repeat: 2
episode_length: 1000
camera: {name: side, width: 84, height: 84}

observation:               # 24 values
  - orientations:
      of: [body/torso, body/right_thigh, body/right_leg, body/right_foot,
           body/left_thigh, body/left_leg, body/left_foot]
      entries: [xx, xz]
  - heights: [body/torso]
  - joint_velocities: all

reward:                    # stand * (5 * move + 1) / 6
  product:
    - sum:                 # stand = (3 * standing + upright) / 4
        - tolerance: {of: {height: body/torso}, bounds: [1.2, .inf], margin: 0.6}
        - affine: {of: {upright: body/torso}, scale: 0.5, offset: 0.5}
      weights: [0.75, 0.25]
    - affine:
        of:
          tolerance:
            of: {sensor: {name: torso_subtreelinvel, index: 0}}   # forward speed, m/s
            bounds: [1.0, .inf]
            margin: 0.5
            sigmoid: linear
            value_at_margin: 0.5
        scale: 0.8333333333333334    # 5/6
        offset: 0.16666666666666666  # 1/6

reset:                     # in the model's joint order, as the class draws
  - joint_position: rooty  # unlimited hinge: any angle
    uniform: [-pi, pi]
  - joint_position: [right_hip, right_knee, right_ankle, left_hip, left_knee, left_ankle]
    uniform: range
