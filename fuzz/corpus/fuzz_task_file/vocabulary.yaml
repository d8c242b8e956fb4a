name: vocabulary
model: package://rltsc_sim/mjcf/arm.xml
substeps: 4
episode_length: 20
actuators: [{name: shoulder, range: [0, 1]}, elbow]
command: {scale: [2, 3], offset: [0, 1]}
observation:
  - positions: {of: [site/tip, body/target], frame: body/base, axes: xz}
  - sensors: all
  - controls: all
  - quantity: {coordinate: {of: site/tip, axis: y, frame: body/hand}}
reward: {sum: [{control_norm: all}, {tolerance: {of: {height: site/tip}, bounds: [0.1, .inf], margin: 0.1, sigmoid: tanh_squared}}], weights: [-0.1, 1]}
termination: [{of: {height: site/tip}, below: 0.01}, {of: {joint_velocity: elbow}, outside: [-20, 20]}]
reset:
  - place: target
    spherical: {azimuth: [0, 2pi], elevation: [0, 0.5], radius: [0.1, 0.3], center: [0, 0, 0.05]}
  - joint_velocity: all
    normal: {mean: 0, std: 0.1}
settle: 5
success: {return_at_least: 10}
