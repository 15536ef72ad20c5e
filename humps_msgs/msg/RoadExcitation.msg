# RoadExcitation: the road input under the front and rear wheels for one run,
# on the run's half-step grid (samples from t = 0, every sample_period_s: the
# half-car's RK4 evaluates the road at the middle of each step). Each wheel's
# displacement and velocity travel as the span of the grid where either is not
# exactly zero (bit pattern, so -0.0 is kept): outside
# [first_index, first_index + len) both are exactly 0.0. On a smooth road the
# span is the wheel's crossing of the hump (5-40 % of the paper's 8 s runs); on
# an ISO 8608 road it is the whole run. Lossless: the half-car expands the spans
# to the series the core computes on. The rear wheel sees the front wheel's
# profile delayed by wheelbase_m / speed. Published by the road node.

std_msgs/Header header            # stamp: time of publication; frame_id unused [-]
uint64 run_id                     # the run_id of the request answered [1]
RunRequest request                # the request this answers, echoed [-]
float64 wheelbase_m               # distance between front and rear axles [m]
float64 sample_period_s           # period of the half-step grid, half the run's output period [s]
uint32 samples                    # samples of each wheel's whole series on that grid, 2 n - 1 for n output samples [1]
uint32 front_first_index          # grid index of front_displacement_m[0] and front_velocity_mps[0] [1]
float64[] front_displacement_m    # road height under the front tyre over its span, positive up [m]
float64[] front_velocity_mps      # time derivative of front_displacement_m, same span [m/s]
uint32 rear_first_index           # grid index of rear_displacement_m[0] and rear_velocity_mps[0] [1]
float64[] rear_displacement_m     # road height under the rear tyre over its span, positive up [m]
float64[] rear_velocity_mps       # time derivative of rear_displacement_m, same span [m/s]
bool success                      # false: the arrays are empty and error_msg says why [-]
string error_msg                  # reason for failure; empty on success [-]
