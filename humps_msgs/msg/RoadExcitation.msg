# RoadExcitation: the road input under the front and rear wheels for one run,
# sampled uniformly from the run's start. The rear wheel sees the front
# wheel's profile delayed by wheelbase_m / speed. Published by the road node.

std_msgs/Header header            # stamp: time of publication; frame_id unused [-]
uint64 run_id                     # the run_id of the request answered [1]
RunRequest request                # the request this answers, echoed [-]
float64 wheelbase_m               # distance between front and rear axles [m]
float64 sample_period_s           # period of the arrays below (first sample at t = 0) [s]
float64[] front_displacement_m    # road height under the front tyre, positive up [m]
float64[] front_velocity_mps      # time derivative of front_displacement_m [m/s]
float64[] rear_displacement_m     # road height under the rear tyre, positive up [m]
float64[] rear_velocity_mps       # time derivative of rear_displacement_m [m/s]
bool success                      # false: the arrays are empty and error_msg says why [-]
string error_msg                  # reason for failure; empty on success [-]
