<?xml version="1.0" encoding="UTF-8"?>
<!--
  tow-sil: Fast DDS (2.14, ROS 2 Jazzy) profile that keeps every DDS packet on this machine.
  Loaded through FASTDDS_DEFAULT_PROFILES_FILE / FASTRTPS_DEFAULT_PROFILES_FILE (set by
  tow_msgs_py.dds.ros_env); the participant profile is the default one, so every rclpy/rclcpp
  node of a tow-sil run uses it.  Checked against share/fastRTPS_profiles.xsd.
    * no builtin transports (they would open UDPv4 on every interface, and multicast);
    * UDPv4 restricted to the loopback interface (interfaceWhiteList 127.0.0.1);
    * shared memory for user data between processes on this host, its port queue 2048 messages;
    * discovery by unicast to the initial peer 127.0.0.1 only (no multicast locators), with
      metatraffic unicast on 127.0.0.1, probing up to 32 participants (processes) per domain;
    * every data writer sends its reliable heartbeat every 50 ms (Fast DDS default: 3 s).  A
      sample the shared-memory transport could not deliver (the reader's port queue full: a
      stalled or slow reader) is repaired only after the reader has seen a heartbeat; with 3 s
      the writer's KEEP_LAST 100 history had moved on by then (~100-1000 ticks at 1-10x real
      time in lockstep) and the sample was lost for good (seen in CI: the recorder one /tug/odom
      short after a 2 s stall; tests/test_network_faults.py forces such drops with a 16-deep
      port queue).  50 ms is 5-50 ticks at 1-10x.
  Use it with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT: with LOCALHOST, rmw_fastrtps (Jazzy)
  appends its own SHM + UDPv4 transports *without* an interface whitelist after loading this
  file (sockets on 0.0.0.0 and on every interface address); with SUBNET it adds the multicast
  group 239.255.0.1 to the initial peers.  SYSTEM_DEFAULT leaves this profile untouched.
  A copy ships as tow_msgs_py/fastdds_loopback.xml (package data); the two must be identical.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tow_sil_udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <!-- unicast discovery probes participant ids 0..31 of the initial peer (default 4:
             a 5th and 6th process would never discover each other) -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>tow_sil_shm</transport_id>
        <type>SHM</type>
        <!-- messages queued to one reading participant (default 512): the recorder takes ~10-15
             per tick, and in lockstep may lag up to network.recorder_lag_ticks (25) + 10 ticks
             behind, ~525 in Case 1: over the default, a full port discards what is pushed -->
        <port_queue_capacity>2048</port_queue_capacity>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tow_sil_loopback_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>tow_sil_udpv4_loopback</transport_id>
          <transport_id>tow_sil_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <data_writer profile_name="tow_sil_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
