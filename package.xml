<?xml version="1.0"?>
<package format="3">
  <name>pr2_assembly</name>
  <version>0.1.0</version>
  <description>
    Plans and simulates a PR2 assembling furniture: the order of moves (task planning), a
    collision-free SE(3) path per part (OMPL + FCL), PR2 arm motions along those paths (closed-form
    IK, timed trajectories), and an ODE physics simulator standing in for Gazebo.
  </description>
  <maintainer email="dev@pr2-assembly.invalid">pr2_assembly developers</maintainer>
  <license>BSD</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <build_export_depend>message_runtime</build_export_depend>
  <exec_depend>message_runtime</exec_depend>

  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>trajectory_msgs</depend>
  <depend>actionlib_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>nav_msgs</depend>
  <depend>visualization_msgs</depend>

  <exec_depend>rospy</exec_depend>
  <exec_depend>actionlib</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>rviz</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-pyode</exec_depend>
  <exec_depend>python3-pykdl</exec_depend>

  <test_depend>rostest</test_depend>
</package>
