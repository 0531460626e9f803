# A collision-free path of one part; poses.header.frame_id is the world frame
string part
geometry_msgs/PoseArray poses
string[] phases                   # per waypoint: depart | transfer | insert
float64 length_m
float64 rotation_rad
float64 straight_length_m         # straight-line lower bounds
float64 straight_rotation_rad
string planner
float64 planning_time_s
