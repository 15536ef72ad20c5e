"""Real vehicle IMU data: stream processing, CSV import, MCAP logs of sensor_msgs/Imu.

ROS-free except where a module says otherwise (``mcap_io`` builds the CDR of
``sensor_msgs/Imu`` itself and needs no rclpy).  The physics stays in
``humps_sim.core`` (``iso2631``, ``imu_head``); this package moves samples.
"""
