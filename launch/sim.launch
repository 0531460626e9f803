<launch>
  <!-- The ODE simulator standing in for Gazebo: /clock, /joint_states, /tf (robot_state_publisher;
       odom -> base_footprint and the parts from the simulator), r_arm_controller/,
       l_arm_controller/, base_controller/ and torso_controller/follow_joint_trajectory, grippers,
       part poses. -->
  <arg name="task" default="worlds/table"/>
  <arg name="real_time_factor" default="0.0"/>  <!-- 0 = as fast as possible -->
  <arg name="sim_machine_address" default="localhost"/>
  <arg name="env_loader" default="$(find pr2_assembly)/tools/env_loader.sh"/>
  <!-- true: the graph ends when the simulator dies (assemble.launch passes false: there the
       orchestrator notices, writes its report naming the lost node, and its exit ends the graph) -->
  <arg name="required" default="true"/>
  <machine name="sim_host" address="$(arg sim_machine_address)" env-loader="$(arg env_loader)"/>

  <param name="use_sim_time" value="true"/>
  <param name="robot_description" textfile="$(find pr2_assembly)/urdf/pr2.urdf"/>
  <node machine="sim_host" pkg="pr2_assembly" type="simulator" name="simulator" output="screen"
        required="$(arg required)">
    <param name="task" value="$(arg task)"/>
    <param name="real_time_factor" value="$(arg real_time_factor)"/>
  </node>
  <node machine="sim_host" pkg="robot_state_publisher" type="robot_state_publisher" name="robot_state_publisher">
    <param name="publish_frequency" value="50.0"/>
  </node>
</launch>
