# The task seen from a base station (pipeline.stations.station_task): where the PR2 stands and
# where the parts lie when these steps start. A field left empty keeps the task folder's value,
# so an empty StationView plans the task as loaded.
geometry_msgs/Pose[] base_pose        # [] or one: base_footprint in the world (m)
float64[] torso_height                # [] or one: torso_lift_joint (m)
string[] parts                        # parts that start elsewhere than task.yaml says ...
geometry_msgs/Pose[] part_poses       # ... and where (world), one per name
pr2_assembly/HeldGrasp[] only_grasps  # a part carried into or out of these steps offers only these
