<!-- The demo session: a simulator stepped by a scripted policy for a few
     episodes; prints each return and ends by itself. -->
<launch>
  <arg name="task" default="cartpole_swingup"/>
  <arg name="seed" default="0"/>
  <arg name="policy" default="random" doc="random, zero or constant"/>
  <arg name="episodes" default="3"/>
  <arg name="rviz" default="false"/>
  <arg name="realtime" default="$(arg rviz)" doc="pace steps to wall time (for watching)"/>

  <include file="$(dirname)/sim.launch">
    <arg name="task" value="$(arg task)"/>
    <arg name="seed" value="$(arg seed)"/>
    <arg name="rviz" value="$(arg rviz)"/>
  </include>

  <node name="scripted_policy" pkg="rltsc_sim" type="rltsc_scripted_policy" output="screen"
        required="true">
    <param name="sim" value="/sim"/>
    <param name="policy" value="$(arg policy)"/>
    <param name="episodes" value="$(arg episodes)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="realtime" value="$(arg realtime)"/>
  </node>
</launch>
