# Like pr2_controllers_msgs/Pr2GripperCommand, plus the arm it is for
string arm                        # right | left
float64 position                  # finger gap, m (0 .. 0.09)
float64 max_effort                # N; negative = no limit
