<!-- A checkpoint's policy acting from a camera topic, as on a robot.
     On a robot (its camera and controller topics):
       roslaunch launch/deploy.launch checkpoint:=$PWD/runs/train image:=/camera/color/image_raw command:=/arm/command
     On a free-running simulator of the checkpoint's task (sim time):
       roslaunch launch/deploy.launch checkpoint:=$PWD/runs/train sim:=true task:=cartpole_swingup
     (a task file's policy: task:=$PWD/config/task_files/arm_reach.yaml; it publishes the file's
     command units, which the simulator converts back)
     The simulator scores every episode on /sim/episode_summary. record:=true
     also records the session into rosbags (bag_dir), to replay and judge offline. -->
<launch>
  <arg name="checkpoint" doc="a checkpoint folder or learner.pt"/>
  <arg name="sim" default="false" doc="start a free-running simulator in namespace 'sim' and act on it"/>
  <arg name="task" default="cartpole_swingup" doc="sim:=true: the task the checkpoint was trained on (a name, or its task file's absolute path)"/>
  <arg name="realtime_factor" default="1.0" doc="sim:=true: sim seconds per wall second"/>
  <arg name="seed" default="0" doc="sim:=true: seed of the first episode (then +1 per episode)"/>
  <arg name="image" default="$(eval '/sim/camera/image_raw' if sim else '/camera/image_raw')" doc="camera topic"/>
  <arg name="command" default="$(eval '/sim/command' if sim else '/command')" doc="where actions go (std_msgs/Float64MultiArray)"/>
  <arg name="episode_start" default="$(eval '/sim/episode_start' if sim else 'episode_start')" doc="restarts the frame stack"/>
  <arg name="trigger" default="timer" doc="timer: act at ~rate; frame: act on every image"/>
  <arg name="rate" default="0" doc="Hz; 0: the trained rate (1 / (control timestep x action repeat))"/>
  <arg name="max_image_age" default="0.5" doc="s: an older image is stale"/>
  <arg name="stale_action" default="zero" doc="zero | hold"/>
  <arg name="fit" default="crop" doc="crop | stretch: how other image sizes become 84x84"/>
  <arg name="device" default="cpu"/>
  <arg name="record" default="false" doc="record the session (camera raw and compressed, commands, diagnostics, tf) to rosbags in bag_dir"/>
  <arg name="bag_dir" default="$(env PWD)/runs/deploy_bags" doc="with record: where the bags go"/>

  <group if="$(arg sim)">
    <!-- sim.launch sets /use_sim_time: the policy's timer follows the sim clock -->
    <include file="$(dirname)/sim.launch">
      <arg name="task" value="$(arg task)"/> <arg name="seed" value="$(arg seed)"/>
      <arg name="mode" value="free_run"/> <arg name="realtime_factor" value="$(arg realtime_factor)"/>
    </include>
  </group>

  <node name="policy" pkg="rltsc_agent" type="rltsc_policy_node" output="screen" required="true">
    <param name="checkpoint" value="$(arg checkpoint)"/>
    <param name="trigger" value="$(arg trigger)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="max_image_age" value="$(arg max_image_age)"/>
    <param name="stale_action" value="$(arg stale_action)"/>
    <param name="fit" value="$(arg fit)"/>
    <param name="device" value="$(arg device)"/>
    <remap from="image" to="$(arg image)"/>
    <remap from="command" to="$(arg command)"/>
    <remap from="episode_start" to="$(arg episode_start)"/>
  </node>

  <node if="$(arg record)" name="recorder" pkg="rltsc_tools" type="rltsc_recorder" output="screen">
    <param name="mode" value="deploy"/>
    <param name="camera" value="$(arg image)"/>
    <param name="command" value="$(arg command)"/>
    <param name="output_dir" value="$(arg bag_dir)"/>
    <param name="prefix" value="deploy"/>
  </node>
</launch>
