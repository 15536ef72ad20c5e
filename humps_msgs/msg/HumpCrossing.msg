# HumpCrossing: one crossing found in an IMU stream by the comfort node's survey
# (humps_sim/core/survey.py; humps_sim/doc/survey.md). Published on hump_crossings
# in the comfort node's namespace (reliable, keep last 100) when the parameter
# imu.hump_crossings is true, once the crossing has ended (no activity for the
# survey's merge gap after it). A figure the data cannot give is NaN.

std_msgs/Header header              # stamp: time of publication; frame_id: the IMU's frame [s, ns; -]
uint32 stream_id                    # the IMU stream it belongs to (as ComfortMetrics.run_id of SOURCE_IMU) [1]
uint32 index                        # its number within the stream, from 1 [1]

uint8 KIND_RAISED_CROSSING = 0      # hump, table or short bump: the body lifted first [-]
uint8 KIND_POTHOLE = 1              # the body dropped first [-]
uint8 KIND_OTHER = 2                # a short event that does not move the body (a joint, a cover) [-]
uint8 kind                          # one of KIND_* [-]

builtin_interfaces/Time start       # the front axle's impact (the IMU's stamps) [s, ns]
builtin_interfaces/Time end         # the last activity of the crossing [s, ns]
float64 speed_mps                   # the crossing's speed (mean over the wheelbase); NaN: unknown [m/s]
string speed_source                 # "gnss" (the receiver's speed, imu.gnss_speed_topic), "axle_delay" or "" (no speed) [-]
float64 latitude_deg                # NaN: no GNSS in the stream [deg]
float64 longitude_deg               # NaN: no GNSS in the stream [deg]

float64 awz_wk_mps2                 # ISO 2631-1 Wk weighted r.m.s. of the vertical over the crossing's window [m/s^2]
float64 vdv_z_mps175                # vibration dose value of the vertical over the window [m/s^1.75]
float64 mtvv_z_mps2                 # largest 1 s running r.m.s. (Wk) within the window [m/s^2]
float64 peak_mps2                   # largest unweighted vertical acceleration above 0.5 Hz in the window [m/s^2]
string comfort_class                # ISO 2631-1 Annex C reaction for the MTVV; "" where not given [-]
float64 band_high_hz                # top of the Wk band the rate carries (0.5 Hz to this) [Hz]
float64 window_start_s              # the figures' window, from the crossing's start [s]
float64 window_end_s                # ... to here [s]
float64 confidence                  # 0 to 1, a ranking aid (survey.md, "Method") [-]
