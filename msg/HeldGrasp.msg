# A grasp of a part on one arm (pr2_assembly.model.Grasp): how it is held, or the only one it offers
string part
string side                       # right | left: the arm holding it
string name
string arm                        # the grasp's own arm choice: right | left | any
geometry_msgs/Pose tool_in_part   # gripper_tool_frame in the part frame (m)
float64 width                     # jaw gap, m
