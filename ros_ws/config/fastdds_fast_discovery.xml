<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the humps workspace: faster discovery of late joiners.

  With the defaults (5 initial announcements, then one every 3 s) a
  publisher that starts after its subscriber often needs about 2.5 s to
  match; with 20 initial announcements 100 ms apart and a lease
  announcement every 0.5 s it matches in under 0.5 s.

  It is the default participant profile, so every ROS 2 node started with
  FASTRTPS_DEFAULT_PROFILES_FILE pointing here (ros_ws/env.sh does that
  unless the variable is already set) uses it. Fast DDS 2.14 reads
  FASTRTPS_DEFAULT_PROFILES_FILE; FASTDDS_DEFAULT_PROFILES_FILE has no
  effect there. Discovery stays on loopback through
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, not through this file.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="humps_fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period>
              <sec>0</sec>
              <nanosec>100000000</nanosec>
            </period>
          </initialAnnouncements>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
