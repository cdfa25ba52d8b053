<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS settings of a one-host run (env.sh exports this file as
     FASTRTPS_DEFAULT_PROFILES_FILE when ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and no profile
     file of the user's is set). The discovery range only limits whom a participant announces
     itself to; Fast DDS's built-in UDPv4 transport still binds every receiving socket to
     0.0.0.0, so RTPS from any host reaching this one would be read. Here every participant
     gets shared memory (what Fast DDS's built-in transports use between local processes) and
     UDPv4 whitelisted to 127.0.0.1, so every socket binds loopback. Transports only: QoS and
     heartbeat timing stay Fast DDS's defaults. The split-host mode (hrm_bringup/hosts.py) sets
     its own profile file (fastdds_split.xml) and never reads this one. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hrm_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>hrm_udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hrm_localhost_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>hrm_shm</transport_id>
          <transport_id>hrm_udpv4_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
