<!-- A training session: training simulator(s) sim_0 ... sim_<n-1>, an
     evaluation simulator sim_eval and the agent, which ends the session when
     it is done (or stopped with Ctrl-C, after writing its checkpoint).
       roslaunch launch/train.launch task:=cartpole_swingup mode:=rltsc env_steps:=100000
       roslaunch launch/train.launch resume:=$PWD/runs/train/checkpoint   (same other args) -->
<launch>
  <arg name="task" default="cartpole_swingup" doc="cartpole_swingup, finger_spin, reacher_easy, cheetah_run, walker_walk, ball_in_cup_catch, or a task file's absolute path (.yaml; the agent sends it to the simulators)"/>
  <arg name="mode" default="rltsc" doc="rltsc, rltsc_no_tsc, curl, sac_state"/>
  <arg name="seed" default="1"/>
  <arg name="env_steps" default="10000" doc="environment steps to train for"/>
  <arg name="action_repeat" default="0" doc="control steps per agent step, for every simulator and the agent (0: the task's own)"/>
  <arg name="num_sims" default="1" doc="training simulators stepped concurrently (1-4)"/>
  <arg name="output_dir" default="$(env PWD)/runs/train" doc="CSV logs, config.yaml, checkpoint/"/>
  <arg name="resume" default="" doc="a checkpoint folder to continue from"/>
  <arg name="settings" default="" doc="more settings, 'key=value key=value' (config/defaults.yaml)"/>
  <arg name="settings_file" default="" doc="a YAML of settings (nested maps for dotted keys), loaded as the agent's private params"/>
  <arg name="sim_timeout" default="30" doc="seconds the agent waits for a simulator that went away"/>
  <arg name="service_timeout" default="10" doc="seconds the agent gives each service call before it treats the simulator as gone"/>
  <arg name="rviz" default="false" doc="watch sim_0's camera and tf"/>
  <arg name="publish_clock" default="$(arg rviz)" doc="sim_0 publishes /clock: the session runs on sim time"/>
  <arg name="record" default="false" doc="record sim_0's episodes to rosbags in output_dir/bags"/>
  <arg name="episodes_per_bag" default="0" doc="with record: a new bag every N episodes (0: one per session)"/>
  <arg name="agent_required" default="true" doc="the session ends when the agent does"/>

  <include file="$(dirname)/sim.launch" pass_all_args="false">
    <arg name="ns" value="sim_0"/> <arg name="task" value="$(arg task)"/> <arg name="action_repeat" value="$(arg action_repeat)"/> <arg name="seed" value="$(arg seed)"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="$(arg publish_clock)"/>
  </include>
  <include if="$(eval num_sims >= 2)" file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_1"/> <arg name="task" value="$(arg task)"/> <arg name="action_repeat" value="$(arg action_repeat)"/> <arg name="frame_prefix" value="sim_1/"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>
  <include if="$(eval num_sims >= 3)" file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_2"/> <arg name="task" value="$(arg task)"/> <arg name="action_repeat" value="$(arg action_repeat)"/> <arg name="frame_prefix" value="sim_2/"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>
  <include if="$(eval num_sims >= 4)" file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_3"/> <arg name="task" value="$(arg task)"/> <arg name="action_repeat" value="$(arg action_repeat)"/> <arg name="frame_prefix" value="sim_3/"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>
  <include file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_eval"/> <arg name="task" value="$(arg task)"/> <arg name="action_repeat" value="$(arg action_repeat)"/> <arg name="frame_prefix" value="sim_eval/"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>

  <node name="agent" pkg="rltsc_agent" type="rltsc_agent_node" output="screen" required="$(arg agent_required)">
    <param name="run_mode" value="train"/>
    <param name="num_simulators" value="$(arg num_sims)"/>
    <param name="eval_simulator" value="sim_eval"/>
    <param name="sim_timeout" value="$(arg sim_timeout)"/>
    <param name="service_timeout" value="$(arg service_timeout)"/>
    <param name="task" value="$(arg task)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="env_steps" value="$(arg env_steps)"/>
    <param name="action_repeat" value="$(arg action_repeat)"/>
    <param name="output_dir" value="$(arg output_dir)"/>
    <param name="resume" value="$(arg resume)"/>
    <param name="settings" value="$(arg settings)"/>
    <rosparam if="$(eval settings_file != '')" command="load" file="$(arg settings_file)"/>
  </node>

  <node if="$(arg record)" name="recorder" pkg="rltsc_tools" type="rltsc_recorder" output="screen">
    <param name="sim" value="sim_0"/>
    <param name="output_dir" value="$(arg output_dir)/bags"/>
    <param name="episodes_per_bag" value="$(arg episodes_per_bag)"/>
  </node>

  <group if="$(arg rviz)">  <!-- sim_0 publishes /clock: sim.launch sets /use_sim_time -->
    <node name="rviz" pkg="rviz" type="rviz" args="-d $(dirname)/../config/rviz/sim.rviz">
      <remap from="/sim/camera/image_raw" to="/sim_0/camera/image_raw"/>
    </node>
  </group>
</launch>
