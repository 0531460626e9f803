<launch>
  <!-- The whole assembly: planners, simulator, robot_state_publisher, optional rviz, and the
       orchestrator that calls the planners' services and executes the motions in simulation. -->
  <arg name="task" default="worlds/table"/>
  <arg name="seed" default="0"/>
  <arg name="planner" default="RRTConnect"/>
  <arg name="method" default="verified"/>
  <arg name="out" default="$(find pr2_assembly)/out"/>
  <arg name="headless" default="true"/>
  <arg name="images" default="false"/>

  <include file="$(find pr2_assembly)/launch/planners.launch">
    <arg name="planner" value="$(arg planner)"/>
    <arg name="method" value="$(arg method)"/>
  </include>
  <include file="$(find pr2_assembly)/launch/sim.launch">
    <arg name="task" value="$(arg task)"/>
  </include>
  <include unless="$(arg headless)" file="$(find pr2_assembly)/launch/rviz.launch"/>

  <node pkg="pr2_assembly" type="assemble" name="assemble" output="screen" required="true"
        args="--task $(arg task) --seed $(arg seed) --planner $(arg planner) --method $(arg method) --out $(arg out) --ros $(eval '' if arg('images') else '--no-images')"/>
</launch>
