# VehicleResponse: the car body's motion that drives the seated driver for one
# run, sampled uniformly from the run's start: what the driver stage reads and
# nothing more. Heave is the body centre of mass's vertical displacement,
# positive up; pitch is the rotation about the lateral axis, with the sign
# convention of the half-car model in humps_sim.core. The rest of the half-car's
# series (heave and pitch accelerations, tyre forces) travel on the companion
# topic vehicle_series (VehicleSeries), published only while something
# subscribes to it. Published by the half-car node.

std_msgs/Header header                     # stamp: time of publication; frame_id unused [-]
uint64 run_id                              # the run_id of the request answered [1]
RunRequest request                         # the request this answers, echoed [-]
float64 sample_period_s                    # period of the arrays below (first sample at t = 0) [s]
float64[] body_heave_m                     # body centre-of-mass vertical displacement from equilibrium [m]
float64[] body_heave_velocity_mps          # body heave velocity [m/s]
float64[] body_pitch_rad                   # body pitch angle from equilibrium [rad]
float64[] body_pitch_rate_radps            # body pitch rate [rad/s]
float64[] body_vertical_acceleration_mps2  # body vertical acceleration at the seat (pelvis) point, vehicle.pelvis_point_behind_cg_m behind the CG [m/s^2]
float64 min_tyre_force_n                   # smallest contact force of either tyre over the run [N]
bool lift_off                              # true: a tyre left the road at some time of the run [-]
bool success                               # false: the arrays are empty and error_msg says why [-]
string error_msg                           # reason for failure; empty on success [-]
