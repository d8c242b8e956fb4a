<!-- train.launch with the simulators on another host: the agent (and its
     learner) here, sim_0 ... sim_<n-1> and sim_eval there. The other host
     needs this workspace built at the same path or at env_loader's, ssh
     access with a key in known_hosts (roslaunch's rules), and
     ROS_MASTER_URI/ROS_IP set so both hosts reach the master and each other.
       roslaunch launch/train_remote.launch sim_host:=simbox num_sims:=2 -->
<launch>
  <arg name="sim_host" doc="address of the simulator host"/>
  <arg name="sim_user" default="$(optenv USER root)"/>
  <arg name="env_loader" default="$(dirname)/../build/devel/env.sh" doc="the workspace's env.sh on that host"/>
  <arg name="task" default="cartpole_swingup"/>
  <arg name="mode" default="rltsc"/>
  <arg name="seed" default="1"/>
  <arg name="env_steps" default="10000"/>
  <arg name="num_sims" default="1" doc="1 or 2 training simulators on the host"/>
  <arg name="output_dir" default="$(env PWD)/runs/train_remote"/>
  <arg name="resume" default=""/>
  <arg name="settings" default=""/>

  <machine name="simulators" address="$(arg sim_host)" user="$(arg sim_user)"
           env-loader="$(arg env_loader)" default="never"/>

  <include file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_0"/> <arg name="task" value="$(arg task)"/> <arg name="machine" value="simulators"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>
  <include if="$(eval num_sims >= 2)" file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_1"/> <arg name="task" value="$(arg task)"/> <arg name="machine" value="simulators"/>
    <arg name="frame_prefix" value="sim_1/"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>
  <include file="$(dirname)/sim.launch">
    <arg name="ns" value="sim_eval"/> <arg name="task" value="$(arg task)"/> <arg name="machine" value="simulators"/>
    <arg name="frame_prefix" value="sim_eval/"/>
    <arg name="required" value="false"/> <arg name="respawn" value="true"/> <arg name="publish_clock" value="false"/>
  </include>

  <node name="agent" pkg="rltsc_agent" type="rltsc_agent_node" output="screen" required="true">
    <param name="run_mode" value="train"/>
    <param name="num_simulators" value="$(arg num_sims)"/>
    <param name="eval_simulator" value="sim_eval"/>
    <param name="task" value="$(arg task)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="env_steps" value="$(arg env_steps)"/>
    <param name="output_dir" value="$(arg output_dir)"/>
    <param name="resume" value="$(arg resume)"/>
    <param name="settings" value="$(arg settings)"/>
  </node>
</launch>
