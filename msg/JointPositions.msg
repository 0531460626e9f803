# Joint positions by name (the name and position fields of sensor_msgs/JointState); rad or m
string[] name
float64[] position
