<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the humps workspace: faster discovery of late joiners.

  With the defaults (5 initial announcements, then one every 3 s) a
  publisher that starts after its subscriber often needs about 2.5 s to
  match; with 20 initial announcements 100 ms apart and a lease
  announcement every 0.5 s it matches in under 0.5 s.

  A participant is dropped by the others when they have heard nothing from
  it for leaseDuration: Fast DDS's default, 20 s, let a node stopped for
  20 s or more (SIGSTOP, a debugger, a machine that swaps) vanish from the
  graph; its writers and readers were unmatched, the runs in flight to it
  lost, and clients saw "the pipeline disconnected". With 120 s a pause of
  up to two minutes costs nothing but the pause; the price is that a node
  killed with SIGKILL stays in the others' graph for up to two minutes
  (launch.sh stops the others then anyway, and they leave at once: a
  stopping participant announces it).

  It is the default participant profile, so every ROS 2 node started with
  FASTRTPS_DEFAULT_PROFILES_FILE pointing here (ros_ws/env.sh does that
  unless the variable is already set) uses it. Fast DDS 2.14 reads
  FASTRTPS_DEFAULT_PROFILES_FILE; FASTDDS_DEFAULT_PROFILES_FILE has no
  effect there. Discovery stays on loopback through
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, not through this file.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <!--
    Fast DDS's own warnings and errors go to stderr, not stdout (its default
    consumer writes everything to stdout): with two pipelines starting at
    once, a shared-memory port that another process held made it print
    "[RTPS_TRANSPORT_SHM Error] Failed init_port ..." into the middle of
    the JSON that `humps optimise` printed, which was then no longer JSON.
  -->
  <log>
    <use_default>FALSE</use_default>
    <consumer>
      <class>StdoutErrConsumer</class>
      <property>
        <name>stderr_threshold</name>
        <value>Log::Kind::Info</value>
      </property>
    </consumer>
  </log>
  <profiles>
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
          <leaseDuration>
            <sec>120</sec>
            <nanosec>0</nanosec>
          </leaseDuration>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <!--
    Reliable writers announce what they hold every 100 ms instead of every
    3 s.  A run-sized message (1 MB) travels as about 16 fragments; when one
    is dropped (a receive queue full on a busy 2-core machine), the reader
    can ask for it again only after the writer's next heartbeat, so with the
    default period a run waited 0-3 s (seen in run.sh's log: bursts of 11
    runs that took 3 s instead of 0.1 s).
  -->
  <data_writer profile_name="humps_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
  </profiles>
</dds>
