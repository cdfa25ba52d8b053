<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS settings of a one-host run: discovery and every socket on loopback, UDPv4 only.
     Used with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (env.sh, conftest.py and the benches
     set both: hrm_bringup/hosts.py localhost_dds_environment), because the LOCALHOST range makes
     rmw_fastrtps add transports of its own to whatever a profile says (shared memory, and
     UDPv4). Fast DDS's shared-memory port allocation fails under load or after a
     killed process ("Failed init_port fastrtps_portN: open_and_lock_file failed",
     eProsima/Fast-DDS#6117), and the participant then never hears part of the graph: a lockstep
     run waited for ever on a joint controller that missed its admission. So:
     - one transport, UDPv4 whitelisted to 127.0.0.1: every socket binds loopback;
     - no multicast (an explicit unicast locator for discovery), discovery by unicast to the
       participant ports of this host (initial peer 127.0.0.1), up to 32 participants per
       domain, as rmw_fastrtps's LOCALHOST mode does;
     - 4 MiB socket buffers (capped by net.core.rmem_max / wmem_max): a 921,600-byte camera
       image is 15 UDP fragments, and with the default 208 KiB a best-effort reader lost half.
     QoS and heartbeat timing stay Fast DDS's defaults. The split-host mode (hrm_bringup/hosts.py)
     sets its own profile file (fastdds_split.xml) and never reads this one. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>hrm_udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="hrm_localhost_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>hrm_udpv4_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
