# A change of station before step `step` (0-based): drive, then torso (base_planning.BaseMove)
int32 step
string part
geometry_msgs/Pose2D start                # base_footprint in the world (m, rad)
geometry_msgs/Pose2D end
float64 torso_start_m
float64 torso_end_m
trajectory_msgs/JointTrajectory drive     # odom_x, odom_y, odom_theta (positions, velocities)
geometry_msgs/Pose2D[] waypoints          # corners of the straight-edge path
float64 torso_duration_s
float64 min_clearance_m
# the part in hand during the drive (pick, drive, place); held_part '' = none
string held_part
string held_label
pr2_assembly/HeldGrasp[] held_grasps
pr2_assembly/JointPositions held_arms     # the holding arm(s)' joints (rad)
geometry_msgs/Pose part_in_base           # the held part in base_footprint
float64 grasp_load                        # largest grasp load ratio along the drive
