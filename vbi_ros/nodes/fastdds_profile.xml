<?xml version="1.0" encoding="UTF-8"?>
<!-- vbi_ros default Fast DDS profile (used unless FASTRTPS_DEFAULT_PROFILES_FILE is set).
     Two changes from Fast DDS's defaults, everything else as it is:
     * participants: 20 initial announcements 50 ms apart (Fast DDS: 5 at 100 ms). On this
       loopback set-up a new participant otherwise took 1.5-2.5 s to discover the ones already
       running (measured); with these, about 0.1 s, so a player or a bridge solver started next
       to a running subscriber finds it within its discovery window.
     * writers: a 10 ms heartbeat instead of 3 s, so reliable readers acknowledge promptly and
       the bridge solver's flow control (waiting until what it published is acknowledged before
       a 1000-deep history could overflow) costs milliseconds, not seconds. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="vbi_ros_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>50000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="vbi_ros_default_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <publisher profile_name="vbi_ros_default_publisher" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>10000000</nanosec></heartbeatPeriod>
    </times>
  </publisher>
</profiles>
