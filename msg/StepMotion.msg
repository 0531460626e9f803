string part
string[] arms
string[] grasps
pr2_assembly/HeldGrasp[] grasp_poses  # the grasps used, as arms: tool pose and width (auto_<k> too)
pr2_assembly/MotionSegment[] segments
