# VehicleSeries: every series of the non-linear 4-DOF half-car for one run
# (body heave and pitch with their rates and accelerations, both tyre contact
# forces), sampled uniformly from the run's start. The companion of
# VehicleResponse on the topic vehicle_series: the half-car node publishes it
# only while something subscribes (a recorder with --record-series, the
# Foxglove bridge, humps topics echo), since no pipeline stage reads it.
# Heave is positive up; pitch follows the half-car model's sign convention.

std_msgs/Header header                     # stamp: time of publication; frame_id unused [-]
uint64 run_id                              # the run_id of the request answered [1]
RunRequest request                         # the request this answers, echoed [-]
float64 sample_period_s                    # period of the arrays below (first sample at t = 0) [s]
float64[] body_heave_m                     # body centre-of-mass vertical displacement from equilibrium [m]
float64[] body_heave_velocity_mps          # body heave velocity [m/s]
float64[] body_heave_acceleration_mps2     # body heave acceleration [m/s^2]
float64[] body_pitch_rad                   # body pitch angle from equilibrium [rad]
float64[] body_pitch_rate_radps            # body pitch rate [rad/s]
float64[] body_pitch_acceleration_radps2   # body pitch acceleration [rad/s^2]
float64[] front_tyre_force_n               # front tyre contact force, compression positive [N]
float64[] rear_tyre_force_n                # rear tyre contact force, compression positive [N]
float64 min_tyre_force_n                   # smallest contact force of either tyre over the run [N]
bool lift_off                              # true: a tyre left the road at some time of the run [-]
bool success                               # false: the arrays are empty and error_msg says why [-]
string error_msg                           # reason for failure; empty on success [-]
