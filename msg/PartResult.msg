string part
float64 position_error_m
float64 orientation_error_rad
bool slipped
bool fell
bool success
string[] fastened_to  # the parts the simulator fixed this one to once seated (fasteners)
