<?xml version="1.0" encoding="UTF-8" ?>
<!-- cowsim's Fast DDS participant profile for runs on one machine (discovery "localhost", the
     default), loaded through FASTRTPS_DEFAULT_PROFILES_FILE and FASTDDS_DEFAULT_PROFILES_FILE
     unless the user set their own (cow_interfaces/dds.py, docs/topics.md). Runs across hosts
     (discovery "subnet") load fastdds_profile_subnet.xml, the same but for the transport.

     Transport: UDPv4 on the loopback interface only, no shared memory. rmw_fastrtps's own
     LOCALHOST range adds Fast DDS's shared-memory transport, and Fast DDS 2.14 crashed in it
     now and then while participants went away together at the end of a run: a SIGSEGV in
     pthread_mutex_clocklock on a mutex of an unmapped segment, seen in the coordinator and in
     node processes (three times in one day of test runs, by the kernel log). So dds.py sets
     ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (rmw leaves the transports to this profile)
     and this profile does what LOCALHOST does, over UDP: sockets bound to 127.0.0.1, no
     multicast locator, the peers found by unicast announcements to 127.0.0.1 on the ports of
     participant ids 0-31 of the domain.

     Discovery announcements and the reliable writers' heartbeat period change. With the
     default announcements (5 initial ones every 0.1 s, then one every 3 s) a participant that
     joins while others are busy starting is often discovered only at the next periodic
     announcement: measured on a 2-core machine, 4 of 5 node processes of a run became visible
     3.9 s after launch instead of ~0.7 s. Announcing every 0.5 s costs a few hundred bytes per
     second per participant on the loopback. QoS set in code (history, depth, durability)
     overrides the profile's. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>cowsim_loopback_udpv4</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
      <maxInitialPeersRange>32</maxInitialPeersRange>
    </transport_descriptor>
  </transport_descriptors>
  <!-- Reliable writers announce what they sent every 0.1 s instead of every 3 s, so a reader
       that lost samples (a burst overflowing its transport queue) asks for them again within
       0.1 s; measured: a full-speed replay of a run into the recorder lost 60-100 % of the
       small messages with the 3 s default (the player was gone before the repair). -->
  <data_writer profile_name="cowsim_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
  <participant profile_name="cowsim_participant" is_default_profile="true">
    <rtps>
      <userTransports><transport_id>cowsim_loopback_udpv4</transport_id></userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>10</count>
            <period><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
          <leaseAnnouncement><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
    </rtps>
  </participant>
</profiles>
