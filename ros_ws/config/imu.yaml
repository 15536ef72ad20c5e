# The comfort node's IMU input (sensor_msgs/Imu on imu_topic -> ISO 2631-1 per window).
# Values are the node's defaults; humps_sim/doc/iso2631.md explains each.
# sample_rate_hz [Hz]: uniform grid the samples are resampled onto (0: from the stream);
# window_s [s]: sliding window (0: the end-of-stream summary only); hop_s [s]: between window
# ends; max_gap_s [s]: a longer jump splits the stream; gravity: static | orientation | none
# (REP 145); gravity_mps2 [m/s^2]; axis_map: seat x,y,z from signed sensor axes (e.g. -y,x,z);
# rotation_rpy_deg [deg]: then roll, pitch, yaw; head_estimate: the driver's head from the
# 10-DOF model; position_behind_cg_m [m]: IMU behind the car's CG; highpass_hz [Hz]: drift
# high-pass of the head estimate; end_timeout_s [s]: a stream ends after this long without
# samples. hump_crossings: survey the stream and publish each crossing on hump_crossings
# (humps_sim/doc/survey.md, "Live"); navsatfix_topic: sensor_msgs/NavSatFix for their
# positions; gnss_speed_topic: geometry_msgs/TwistStamped for their speeds ("": none).
/**/comfort:
  ros__parameters:
    imu_topic: /imu/data
    imu:
      sample_rate_hz: 0.0
      window_s: 10.0
      hop_s: 1.0
      max_gap_s: 0.05
      gravity: static
      gravity_mps2: 9.80665
      axis_map: "x,y,z"
      rotation_rpy_deg: [0.0, 0.0, 0.0]
      head_estimate: true
      position_behind_cg_m: 0.0
      highpass_hz: 0.05
      end_timeout_s: 2.0
      process_period_s: 0.1
      hump_crossings: false
      navsatfix_topic: ""
      gnss_speed_topic: ""
