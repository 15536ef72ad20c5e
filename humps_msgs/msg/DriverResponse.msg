# DriverResponse: the response of the seated 10-DOF driver (with the seat)
# to the car body's motion for one run, sampled uniformly from the run's
# start. Vertical is positive up, horizontal positive forward (REP 103).
# Published by the driver node; the comfort node turns it into metrics, and
# reads every array below. Without the seat's own degree of freedom
# (request.seat_dof false) the seat moves with the body at the seat point, so
# seat_vertical_acceleration_mps2 is left empty: it equals
# body_vertical_acceleration_mps2.

std_msgs/Header header                                # stamp: time of publication; frame_id unused [-]
uint64 run_id                                         # the run_id of the request answered [1]
RunRequest request                                    # the request this answers, echoed [-]
float64 sample_period_s                               # period of the arrays below (first sample at t = 0) [s]
float64[] head_vertical_acceleration_mps2             # head vertical acceleration [m/s^2]
float64[] head_horizontal_acceleration_mps2           # head horizontal acceleration from head pitch, lh * phi'' as in the paper [m/s^2]
float64[] head_absolute_horizontal_acceleration_mps2  # head absolute horizontal acceleration, x4'' + lh * phi'' [m/s^2]
float64[] seat_vertical_acceleration_mps2             # seat vertical acceleration; empty when request.seat_dof is false (then the body's, below) [m/s^2]
float64[] body_vertical_acceleration_mps2             # car body vertical acceleration at the seat point [m/s^2]
float64 min_tyre_force_n                              # smallest tyre contact force of the run, passed on from the half-car [N]
bool lift_off                                         # true: a tyre left the road during the run [-]
bool success                                          # false: the arrays are empty and error_msg says why [-]
string error_msg                                      # reason for failure; empty on success [-]
