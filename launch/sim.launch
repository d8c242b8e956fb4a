<!-- One simulator node in namespace $(arg ns): /$(arg ns)/step, /$(arg ns)/reset,
     /$(arg ns)/camera/image_raw, ... Optionally rviz on its camera and tf. -->
<launch>
  <arg name="task" default="cartpole_swingup" doc="cartpole_swingup, finger_spin, reacher_easy, cheetah_run, walker_walk, ball_in_cup_catch, or a task file's absolute path (.yaml)"/>
  <arg name="seed" default="0"/>
  <arg name="action_repeat" default="0" doc="0: the task's default"/>
  <arg name="image_width" default="0" doc="0: the task's (84 unless its file says)"/>
  <arg name="image_height" default="0" doc="0: the task's (84 unless its file says)"/>
  <arg name="camera" default="" doc="camera name or index ('': the task's, else camera 0)"/>
  <arg name="ns" default="sim"/>
  <arg name="frame_prefix" default="" doc="tf prefix, for several simulators"/>
  <arg name="publish_clock" default="true"/>
  <arg name="mode" default="lockstep" doc="lockstep (stepped by the step service) | free_run (advances on its own)"/>
  <arg name="realtime_factor" default="1.0" doc="free_run: sim seconds per wall second"/>
  <arg name="rviz" default="false"/>
  <arg name="publish_images" default="true"/>
  <arg name="required" default="true" doc="the launch ends if this simulator dies"/>
  <arg name="respawn" default="false" doc="restart this simulator if it dies (not with required)"/>
  <arg name="randomize" default="" doc="domain randomisation, KEY=VALUE words: 'visual.level=color_hard seed=3 physics.mass=0.8,1.2' (docs/randomization.md)"/>
  <arg name="machine" default="" doc="a &lt;machine&gt; declared by the including launch file ('' = this host)"/>

  <!-- A simulator that publishes /clock makes the whole session run on sim
       time: tf, rviz, rosbag and timers then agree with the stamps. -->
  <param if="$(arg publish_clock)" name="/use_sim_time" value="true"/>

  <group ns="$(arg ns)">
    <node name="sim" pkg="rltsc_sim" type="rltsc_sim_node" output="screen"
          required="$(arg required)" respawn="$(arg respawn)" respawn_delay="1"
          machine="$(arg machine)">
      <param name="task" value="$(arg task)"/>
      <param name="seed" value="$(arg seed)"/>
      <param name="action_repeat" value="$(arg action_repeat)"/>
      <param name="image_width" value="$(arg image_width)"/>
      <param name="image_height" value="$(arg image_height)"/>
      <param name="camera" value="$(arg camera)"/>
      <param name="frame_prefix" value="$(arg frame_prefix)"/>
      <param name="publish_clock" value="$(arg publish_clock)"/>
      <param name="publish_images" value="$(arg publish_images)"/>
      <param name="mode" value="$(arg mode)"/>
      <param name="realtime_factor" value="$(arg realtime_factor)"/>
      <param name="randomize" value="$(arg randomize)"/>
    </node>
  </group>

  <group if="$(arg rviz)">
    <node name="rviz" pkg="rviz" type="rviz" args="-d $(dirname)/../config/rviz/sim.rviz"/>
  </group>
</launch>
