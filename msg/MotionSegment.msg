# One segment of a step's motion: a joint trajectory (all arms involved) and/or gripper commands
string kind                       # move | approach | grasp | carry | release | retreat | home
string[] arms
trajectory_msgs/JointTrajectory trajectory
pr2_assembly/GripperCommand[] gripper
