# One move of one part (poses in the world frame, metres / unit quaternions)
string part
string stage                      # "prepare" (to a parking slot) or "build" (to the goal)
geometry_msgs/Pose start
geometry_msgs/Pose target
geometry_msgs/Vector3 depart      # unit vector: straight lift out of the start pose
geometry_msgs/Vector3 approach    # unit vector: straight final insertion into the target
string reason
