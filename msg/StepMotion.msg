string part
string[] arms
string[] grasps
pr2_assembly/MotionSegment[] segments
