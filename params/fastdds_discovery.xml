<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS participant profile that scripts/setup.sh exports for every ft_formation
  process (FASTRTPS_DEFAULT_PROFILES_FILE, unless the user set a profile of their own).

  Why: a node restarted during a run (scripts/run_formation.sh restart, issue 13) must be
  matched again within a second. With Fast DDS's defaults (5 initial announcements 0.1 s
  apart, then one every 3 s) an exchange missed at start waits for the next periodic
  announcement: of 10 restarts measured on the 2-core machine, the vehicles node used the
  restarted agent's commands 0.25-2.68 s after it was up, 5 of them later than 2 s (its
  first measurement up to 2.89 s). Re-announcing every 0.5 s (and 10 initial
  announcements 50 ms apart): -0.19..0.69 s in 6 of 6 (first measurement <= 0.89 s).
  Cost: one small participant message per node every 0.5 s.
  Only discovery timing is set here; transports, QoS and the discovery range
  (ROS_AUTOMATIC_DISCOVERY_RANGE) stay as rmw_fastrtps sets them.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="ft_formation_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>10</count>
            <period><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <!--
    Reliable writers repair a sample their new reader missed at the next heartbeat: one
    every 3 s by default. A restarted topology manager's latched message reached the
    recorder 3.0-3.3 s after the manager was up in 3 of 5 restarts (1.0 s in the other
    two), and the agents kept a stale mode as long; one CI run saw 7.6 s. Heartbeats
    every 0.2 s (Fast DDS sends them only while a sample is not yet acknowledged).
  -->
  <data_writer profile_name="ft_formation_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>200000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
