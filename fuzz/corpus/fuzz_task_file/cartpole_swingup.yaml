# cartpole_swingup as a task file: the same observations, rewards and resets
# as the registered C++ class (rltsc_sim/core/src/tasks/cartpole_swingup.cpp).
# A pole hinged on a cart starts hanging down and must be swung up and
# balanced, the cart centred, with little control and motion.
name: cartpole_swingup
description: swing a pole up from hanging and balance it (DMC cartpole swingup)
model: package://rltsc_sim/mjcf/cartpole.xml
control_timestep: 0.01
action_repeat: 8
episode_length: 1000
camera: {name: fixed, width: 84, height: 84}

observation:               # 5 values
  - joint_positions: [slider]
  - orientations: {of: body/pole_1, entries: [zz, xz]}   # cosine, sine of the pole angle
  - joint_velocities: [slider, hinge_1]

reward:                    # upright * centred * small control * small velocity
  product:
    - affine: {of: {upright: body/pole_1}, scale: 0.5, offset: 0.5}
    - affine:
        of: {tolerance: {of: {joint_position: slider}, bounds: [0, 0], margin: 2}}
        scale: 0.5
        offset: 0.5
    - affine:
        of:
          tolerance:
            of: {control: slide}
            bounds: [0, 0]
            margin: 1
            sigmoid: quadratic
            value_at_margin: 0
        scale: 0.2
        offset: 0.8
    - affine:
        of: {tolerance: {of: {joint_velocity: hinge_1}, bounds: [0, 0], margin: 5}}
        scale: 0.5
        offset: 0.5

reset:
  - joint_position: slider
    normal: {mean: 0, std: 0.01}
  - joint_position: hinge_1
    normal: {mean: pi, std: 0.01}
  - joint_velocity: all
    normal: {std: 0.01}
