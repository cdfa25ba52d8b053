<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS settings of the split rig (hrm_bringup/hosts.py): reliable writers announce what
     they sent every 20 ms instead of every 3 s, and readers answer a heartbeat at once, so a
     sample lost on a link is repaired within a few milliseconds instead of seconds. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="hrm_split_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>20000000</nanosec></heartbeatPeriod>
        <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
      </times>
    </data_writer>
    <data_reader profile_name="hrm_split_reader" is_default_profile="true">
      <times>
        <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
      </times>
    </data_reader>
  </profiles>
</dds>
