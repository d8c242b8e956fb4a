# A task file whose reset, reward, observation and termination come from a
# plugin class (src/cartpole_energy.cpp); the file keeps the rest.
name: cartpole_energy
model: package://rltsc_sim/mjcf/cartpole.xml
control_timestep: 0.01
action_repeat: 8
episode_length: 500
camera: fixed
plugin: librltsc_example_tasks.so:CartpoleEnergy
