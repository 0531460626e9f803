"""ROS 1 nodes and message conversions: the only place rospy and ROS messages are imported."""
